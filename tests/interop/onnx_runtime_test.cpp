// ONNX export parity in ONNX Runtime (npm onnxruntime-node, driven through scripts/ort_run.js) on the golden inputs.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "autograd/grad_mode.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "nn/models/factory.h"
#include "interop/onnx_export.h"
#include "support/cli_run.h"
#include "support/node.h"
#include "support/scratch.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::nn;
using namespace grasp::interop;

namespace {

void write_f32(const std::filesystem::path& p, const std::vector<float>& v) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
}

// `node ort_run.js ... compare` on model `s` and input x against our forward; returns its run.
grasp::testing::CliRun compare_in_ort(const grasp::testing::Scratch& dir, GraspModel& model, const OnnxExportSummary& s,
                                      const ag::Tensor& x) {
  write_file_atomic(dir.dir / "model.onnx", s.bytes.data(), s.bytes.size());
  write_f32(dir.dir / "x.f32", x.to_vector());
  model.eval();
  ag::NoGradGuard ng;
  const GraspOutput out = model.forward(x);
  write_f32(dir.dir / "pos.f32", out.pos.to_vector());
  write_f32(dir.dir / "cos.f32", out.cos.to_vector());
  write_f32(dir.dir / "sin.f32", out.sin.to_vector());
  write_f32(dir.dir / "width.f32", out.width.to_vector());
  std::string dims;
  for (int64_t d : x.shape()) dims += (dims.empty() ? "" : ",") + std::to_string(d);
  const std::string cmd = "NODE_PATH='" + grasp::testing::node_modules() + "' node '" GRASP_SOURCE_DIR "/scripts/ort_run.js' '" +
                          (dir.dir / "model.onnx").string() + "' '" + (dir.dir / "x.f32").string() + "' " + dims +
                          " compare '" + dir.dir.string() + "/'";
  return grasp::testing::run_command(dir, cmd);
}

}  // namespace

TEST(OnnxRuntime, MatchesOurForwardOnTheAuthorsCheckpoints) {
  if (!grasp::testing::node_installed()) GTEST_SKIP() << "node is not installed; skipping ONNX Runtime parity";
  ASSERT_TRUE(std::filesystem::exists(grasp::testing::node_modules() + "/onnxruntime-node/package.json"))
      << "onnxruntime-node is missing from " << grasp::testing::node_modules() << " (scripts/setup.sh installs it)";
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(grconv, "weights/grconvnet3_ch16_epoch30.safetensors");
  const auto inputs = read_safetensors(ipath);
  for (const auto& path : {ginnet, grconv}) {
    auto model = load_model(path);
    OnnxExportOptions o;
    o.dynamic_batch = true;
    const OnnxExportSummary s = export_onnx(*model, o);
    for (const std::string id : {"pcd0100", "pcd0101"}) {
      grasp::testing::Scratch dir("ort");
      const ag::Tensor x = ag::Tensor::from_vector({1, 4, 224, 224}, inputs.at(id + ".input").to_f32());
      const auto r = compare_in_ort(dir, *model, s, x);
      EXPECT_EQ(r.code, 0) << path.filename() << " " << id << ": " << r.out << r.err;
      EXPECT_NE(r.out.find("max_abs_diff"), std::string::npos) << r.out;
    }
  }
}

TEST(OnnxRuntime, ADifferentModelFailsTheComparison) {
  // The comparison can fail: GR-ConvNet's graph against GI-NNet's outputs.
  if (!grasp::testing::node_installed()) GTEST_SKIP() << "node is not installed";
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(grconv, "weights/grconvnet3_ch16_epoch30.safetensors");
  const auto inputs = read_safetensors(ipath);
  auto ours = load_model(ginnet);
  auto other = load_model(grconv);
  const OnnxExportSummary s = export_onnx(*other, OnnxExportOptions{});
  grasp::testing::Scratch dir("ort_bad");
  const ag::Tensor x = ag::Tensor::from_vector({1, 4, 224, 224}, inputs.at("pcd0100.input").to_f32());
  const auto r = compare_in_ort(dir, *ours, s, x);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
}

TEST(OnnxRuntime, RGINNetMatchesOurForward) {
  // The VQ-VAE of models/ (real codebook, its trained decoder: the paper's N(0, 1) re-initialised
  // decoder gives outputs of 1e6 and more, where 1e-4 is below float resolution) and a fresh GI-NNet.
  if (!grasp::testing::node_installed()) GTEST_SKIP() << "node is not installed";
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  const auto vq = std::filesystem::path(GRASP_SOURCE_DIR) / "models/vqvae_cornell75.safetensors";
  ModelConfig c;
  c.arch = "rginnet";
  c.input_channels = 3;
  c.vqvae_checkpoint = vq.string();
  c.vqvae = read_vqvae_config(read_safetensors(vq));
  c.decoder_init = "vqvae";
  auto model = make_model(c);
  OnnxExportOptions o;
  o.dynamic_batch = true;
  const OnnxExportSummary s = export_onnx(*model, o);
  // The RGB channels of the two golden Cornell inputs (a real image's codes, not noise's: on noise a
  // wrongly scaled distance still picked the same codes).
  const auto inputs = read_safetensors(ipath);
  std::vector<float> x;
  for (const std::string id : {"pcd0100", "pcd0101"}) {
    const std::vector<float> rgbd = inputs.at(id + ".input").to_f32();  // [4, 224, 224], depth first
    x.insert(x.end(), rgbd.begin() + 224 * 224, rgbd.end());
  }
  grasp::testing::Scratch dir("ort_rginnet");
  const auto r = compare_in_ort(dir, *model, s, ag::Tensor::from_vector({2, 3, 224, 224}, x));
  EXPECT_EQ(r.code, 0) << r.out << r.err;
}
