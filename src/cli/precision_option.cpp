// The shared --precision option: parsed by CLI11, applied through kernels::set_conv_precision.
#include "cli/precision_option.h"

#include "autograd/kernels/conv.h"

namespace grasp::cli {

void add_precision_option(CLI::App& sub, std::string& precision) {
  sub.add_option("--precision", precision,
                 "Convolution arithmetic: fp32, or bf16 (bfloat16 products, float32 sums; needs AVX512_BF16)")
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->capture_default_str();
}

void apply_precision(const std::string& precision) {
  kernels::set_conv_precision(kernels::conv_precision_from_name(precision, "--precision"));
}

}  // namespace grasp::cli
