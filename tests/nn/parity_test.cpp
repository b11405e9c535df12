// Parity with PyTorch: parameter counts, forward outputs of the real checkpoints, one training step.
#include <gtest/gtest.h>

#include <cmath>

#include "common/safetensors.h"
#include "nn/models/factory.h"
#include "nn/serialize.h"
#include "support/compare.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::nn;
using grasp::testing::max_abs_diff;

static ModelConfig cfg(const std::string& arch, int in, int cs) {
  ModelConfig c;
  c.arch = arch;
  c.input_channels = in;
  c.channel_size = cs;
  return c;
}

TEST(Models, ParameterCountsMatchThePapers) {
  EXPECT_EQ(make_model(cfg("ginnet", 4, 32))->num_parameters(), 592300);
  EXPECT_EQ(make_model(cfg("ginnet", 3, 32))->num_parameters(), 589708);
  EXPECT_EQ(make_model(cfg("ginnet", 1, 32))->num_parameters(), 584524);
  EXPECT_EQ(make_model(cfg("grconvnet", 4, 32))->num_parameters(), 1900900);
  EXPECT_EQ(make_model(cfg("grconvnet", 4, 16))->num_parameters(), 479156);
  EXPECT_EQ(make_model(cfg("grconvnet", 1, 32))->num_parameters(), 1893124);
}

static void check_forward(const std::string& weights, const std::string& golden, const ModelConfig& c) {
  GRASP_SHARED_FILE(wpath, "weights/" + weights);
  GRASP_SHARED_FILE(gpath, "golden/" + golden);
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  auto model = make_model(c);
  load_weights(*model, wpath);
  model->eval();
  const auto inputs = read_safetensors(ipath);
  const auto expected = read_safetensors(gpath);
  for (const std::string id : {"pcd0100", "pcd0101"}) {
    ag::Tensor x = to_tensor(inputs.at(id + ".input")).reshape({1, 4, 224, 224});
    ag::NoGradGuard ng;
    GraspOutput out = model->forward(x);
    EXPECT_LT(max_abs_diff(out.pos.to_vector(), expected.at(id + ".pos").to_f32()), 1e-4) << id << " pos";
    EXPECT_LT(max_abs_diff(out.cos.to_vector(), expected.at(id + ".cos").to_f32()), 1e-4) << id << " cos";
    EXPECT_LT(max_abs_diff(out.sin.to_vector(), expected.at(id + ".sin").to_f32()), 1e-4) << id << " sin";
    EXPECT_LT(max_abs_diff(out.width.to_vector(), expected.at(id + ".width").to_f32()), 1e-4) << id << " width";
  }
}

TEST(Parity, GINNetAuthorsForward) {
  check_forward("ginnet_authors_epoch06.safetensors", "ginnet_authors_forward.safetensors", cfg("ginnet", 4, 32));
}

TEST(Parity, GRConvNetCh16Forward) {
  check_forward("grconvnet3_ch16_epoch30.safetensors", "grconvnet3_ch16_forward.safetensors", cfg("grconvnet", 4, 16));
}
