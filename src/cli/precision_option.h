// `--precision fp32|bf16` of grasp eval / predict / forward / bench: the arithmetic of the convolution GEMMs.
#pragma once
#include <CLI/CLI.hpp>
#include <string>

namespace grasp::cli {

// Adds --precision to `sub`, stored in `precision` ("fp32" or "bf16"; default fp32).
void add_precision_option(CLI::App& sub, std::string& precision);
// Sets the process's conv precision (kernels::set_conv_precision): bf16 on a CPU without
// AVX512_BF16 throws grasp::Error, one line naming the instruction set.
void apply_precision(const std::string& precision);

}  // namespace grasp::cli
