// `grasp forward` end to end on the real checkpoints: outputs match PyTorch's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "autograd/kernels/bgemm.h"
#include "common/safetensors.h"
#include "support/compare.h"
#include "support/scratch.h"
#include "support/shared.h"

using namespace grasp;
using grasp::testing::max_abs_diff;

// Runs grasp forward and compares the four maps with PyTorch's within `tolerance`; `worst` (if given) gets the largest difference.
static void forward_matches(const std::string& weights, const std::string& golden, const std::string& args,
                            double tolerance = 1e-4, double* worst = nullptr) {
  GRASP_SHARED_FILE(w, "weights/" + weights);
  GRASP_SHARED_FILE(g, "golden/" + golden);
  GRASP_SHARED_FILE(in, "golden/cornell_inputs_targets.safetensors");
  const grasp::testing::Scratch scratch("forward");
  const auto out = scratch / "forward.safetensors";
  const std::string cmd = std::string(GRASP_BINARY) + " forward --checkpoint " + w.string() + " " + args + " --input " +
                          in.string() + " --key pcd0101.input --out " + out.string() + " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  ASSERT_TRUE(std::filesystem::exists(out)) << cmd << " wrote nothing";
  const auto mine = read_safetensors(out), ref = read_safetensors(g);
  for (const std::string k : {"pos", "cos", "sin", "width"}) {
    EXPECT_EQ(mine.at(k).shape, (std::vector<int64_t>{224, 224}));
    const double d = max_abs_diff(mine.at(k).to_f32(), ref.at("pcd0101." + k).to_f32());
    EXPECT_LT(d, tolerance) << k;
    if (worst) *worst = std::max(*worst, d);
  }
}

TEST(CliForward, GINNetAuthorsWithArchOnly) {
  forward_matches("ginnet_authors_epoch06.safetensors", "ginnet_authors_forward.safetensors", "--arch ginnet");
}

// --precision bf16: the bf16 convolution GEMMs and FFT channel products keep the maps within a
// bf16-sized distance of PyTorch's float32 forward (measured on pcd0101: 2.2-8.4e-3 at most, 1-2e-4
// on average; with the GEMMs alone in bf16 0.8-2.8e-3), and outside float32's 1e-4 (bf16 ran).
TEST(CliForward, GINNetInBf16StaysNearPyTorch) {
  if (!kernels::cpu_has_bf16()) GTEST_SKIP() << "this CPU has no AVX512_BF16: --precision bf16 cannot run here";
  double worst = 0;
  forward_matches("ginnet_authors_epoch06.safetensors", "ginnet_authors_forward.safetensors",
                  "--arch ginnet --precision bf16", 1e-2, &worst);
  EXPECT_GT(worst, 1e-4) << "as close as float32: the bf16 path did not run";
}

TEST(CliForward, GRConvNetCh16) {
  forward_matches("grconvnet3_ch16_epoch30.safetensors", "grconvnet3_ch16_forward.safetensors",
                  "--arch grconvnet --channel-size 16");
}

TEST(CliForward, ForeignWeightsNeedNoArchitectureFlags) {
  // architecture from the key names (res1.* -> grconvnet), channel size 16 from conv1.weight
  forward_matches("grconvnet3_ch16_epoch30.safetensors", "grconvnet3_ch16_forward.safetensors", "");
}

TEST(CliForward, BadInputGivesOneLineErrorAndNonZeroExit) {
  GRASP_SHARED_FILE(w, "weights/ginnet_authors_epoch06.safetensors");
  const std::string cmd = std::string(GRASP_BINARY) + " forward --checkpoint " + w.string() + " --arch grconvnet --input " +
                          w.string() + " --out /dev/null 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[4096] = {0};
  std::string text;
  while (fgets(buf, sizeof buf, p)) text += buf;
  const int rc = pclose(p);
  EXPECT_NE(rc, 0);
  EXPECT_NE(text.find("grasp: error:"), std::string::npos) << text;
  EXPECT_NE(text.find("not a 'grconvnet' one: leave --arch out"), std::string::npos) << text;
}
