// Runs `grasp bench --quick`: the JSON keys of the issue, FLOP counts against the layer table, bad options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "autograd/kernels/bgemm.h"
#include "support/cli_run.h"
#include "support/node.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::Scratch;

// Direct-convolution FLOPs of one GI-NNet forward (RGB-D, cs 32) on a 224 x 224 image, from the
// layer table of REFERENCE.md 1.1: 2 * C_out * H_out * W_out * C_in * k^2 per conv; a transposed
// conv counts as the conv whose input gradient it is (2 * C_in * H_in * W_in * C_out * k^2).
double ginnet_forward_flops() {
  auto conv = [](double cin, double cout, double k, double hout) { return 2 * cout * hout * hout * cin * k * k; };
  double f = conv(4, 32, 9, 224) + conv(32, 64, 4, 112) + conv(64, 128, 4, 56);
  const double inception = conv(128, 36, 1, 56) + conv(128, 32, 1, 56) + conv(32, 68, 3, 56) + 2 * conv(128, 8, 1, 56) +
                           conv(8, 16, 5, 56);
  f += 5 * inception;
  f += conv(128, 64, 4, 56);   // conv4: ConvT 128 -> 64 on 56 x 56 inputs
  f += conv(64, 32, 4, 113);   // conv5: ConvT 64 -> 32 on 113 x 113
  f += conv(32, 32, 9, 225);   // conv6: ConvT 32 -> 32 k9 on 225 x 225
  f += 4 * conv(32, 1, 2, 224);  // heads
  return f;
}

TEST(BenchCli, QuickRunWritesTheIssueKeysAndCountsConvFlops) {
  Scratch s("bench");
  const auto json_path = s.dir / "bench.json";
  const CliRun r = grasp::testing::run_grasp(s, "bench --quick --json " + json_path.string());
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* name :
       {"gemm", "ginnet_train", "ginnet_infer", "ginnet_infer_batch", "grconvnet_train", "vqvae_train", "rginnet_train"})
    EXPECT_NE(r.out.find("| " + std::string(name) + " |"), std::string::npos) << name << " missing from\n" << r.out;
  const nlohmann::json j = nlohmann::json::parse(grasp::testing::slurp(json_path));
  for (const char* key : {"gemm_gflops", "ginnet_train_step_s", "ginnet_train_gflops", "ginnet_infer_ms",
                          "ginnet_train_peak_rss_mb", "grconvnet_train_step_s", "vqvae_train_step_s",
                          "rginnet_train_step_s", "ginnet_infer_images_per_s", "ginnet_infer_b8_images_per_s"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    const double v = j[key];
    EXPECT_TRUE(std::isfinite(v) && v > 0) << key << " = " << v;
  }
  EXPECT_GE(j["threads"].get<int>(), 1);
  EXPECT_FALSE(j["cpu"].get<std::string>().empty());

  const double fwd = ginnet_forward_flops();
  double infer_flops = 0, train_flops = 0;
  for (const auto& c : j["cases"]) {
    if (c["name"] == "ginnet_infer") infer_flops = c["flops"];
    if (c["name"] == "ginnet_infer_batch") EXPECT_NEAR(c["flops"].get<double>() / (8 * fwd), 1.0, 1e-9);
    if (c["name"] == "ginnet_train") train_flops = c["flops"];
  }
  EXPECT_NEAR(infer_flops / fwd, 1.0, 1e-9);
  // training at batch 8: forward, input and weight gradients (3 passes), but no input gradient
  // for conv1 (its input is the image)
  const double conv1 = 2.0 * 32 * 224 * 224 * 4 * 81;
  EXPECT_NEAR(train_flops / (8 * (3 * fwd - conv1)), 1.0, 1e-9);
  EXPECT_NEAR(j["ginnet_train_gflops"].get<double>(), train_flops / j["ginnet_train_step_s"].get<double>() * 1e-9, 1e-6);
  // The fp32 cases never reach the bf16 GEMM.
  for (const auto& c : j["cases"])
    if (c["name"].get<std::string>().find("bf16") == std::string::npos)
      EXPECT_EQ(c["bf16_gemm_calls"].get<uint64_t>(), 0u) << c["name"];
  // The bf16 twins of the GI-NNet cases, in the same run where the CPU has AVX512_BF16.
  if (!grasp::kernels::cpu_has_bf16()) return;
  for (const char* key : {"ginnet_train_step_bf16_s", "ginnet_infer_bf16_ms", "rginnet_train_step_bf16_s"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    EXPECT_GT(j[key].get<double>(), 0) << key;
  }
  for (const auto& c : j["cases"]) {
    if (c["name"].get<std::string>().find("bf16") != std::string::npos)
      EXPECT_GT(c["bf16_gemm_calls"].get<uint64_t>(), 0u) << c["name"] << " did not run on the bf16 GEMM";
    if (c["name"] == "ginnet_train_bf16") {
      EXPECT_EQ(c["flops"].get<double>(), train_flops);
    }
    if (c["name"] == "ginnet_infer_bf16") {
      EXPECT_EQ(c["flops"].get<double>(), infer_flops);
    }
    if (c["name"] == "rginnet_train_bf16") {
      for (const auto& f32 : j["cases"])
        if (f32["name"] == "rginnet_train") EXPECT_EQ(c["flops"].get<double>(), f32["flops"].get<double>());
    }
  }
}

TEST(BenchCli, Bf16OnACpuWithoutItIsOneLineAndExitTwo) {
  Scratch s("bench_no_bf16");
  for (const char* args : {"bench --layers --quick --batch 1 --size 32 --precision bf16", "bench --quick --only ginnet_infer_bf16"}) {
    const CliRun r = grasp::testing::run_command(s, std::string("GRASP_PRETEND_NO_BF16=1 ") + GRASP_BINARY + " " + args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find("AVX512_BF16"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line:\n" << r.err;
  }
  const CliRun r = grasp::testing::run_grasp(s, "bench --layers --precision fp16");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("--precision"), std::string::npos) << r.err;
}

TEST(BenchCli, BadOptionsGiveOneLineAndExitTwo) {
  Scratch s("bench_bad");
  CliRun r = grasp::testing::run_grasp(s, "bench --only ginnet_train,nosuch");
  EXPECT_EQ(r.code, 2);  // a bad value
  EXPECT_NE(r.err.find("unknown case 'nosuch'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ginnet_infer"), std::string::npos) << r.err;  // lists the known ones
  r = grasp::testing::run_grasp(s, "bench --batch 0");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--batch must be >= 1, got 0"), std::string::npos) << r.err;
}

}  // namespace

TEST(BenchCli, OnnxRunTimesThreeRuntimesOnOneModel) {
  Scratch s("bench_onnx");
  const auto json_path = s.dir / "onnx.json";
  const std::string modules = grasp::testing::node_modules();
  const CliRun r = grasp::testing::run_command(
      s, "GRASP_NODE_MODULES='" + modules + "' GRASP_ORT_SCRIPT='" GRASP_SOURCE_DIR "/scripts/ort_run.js' " GRASP_BINARY
         " bench --onnx --quick --batches 1,2 --size 64 --json " + json_path.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("| 1 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| 2 |"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(grasp::testing::slurp(json_path));
  std::vector<std::string> keys = {"ginnet_infer_ms", "opencv_dnn_infer_ms", "ginnet_infer_ms_b2", "opencv_dnn_infer_ms_b2"};
  if (grasp::testing::node_installed()) keys.insert(keys.end(), {"onnxruntime_infer_ms", "onnxruntime_infer_ms_b2"});
  for (const auto& key : keys) {
    ASSERT_TRUE(j.contains(key)) << key << " in " << j.dump();
    EXPECT_GT(j[key].get<double>(), 0) << key;
  }
  // The exported graph computes what our forward does (OpenCV's outputs against ours).
  for (const auto& row : j["rows"]) EXPECT_LT(row["max_abs_diff_opencv"].get<double>(), 1e-4) << row.dump();
}

TEST(BenchCli, OnnxBadOptionsAreRefused) {
  Scratch s("bench_onnx_bad");
  const CliRun r = grasp::testing::run_grasp(s, "bench --onnx --quick --batches 0");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("batch"), std::string::npos) << r.err;
}

// --layers: every convolution of GI-NNet, each with its forward, input-gradient and weight-gradient
// pass (conv1's input is the image: no input gradient), the algorithm and FLOPs of each, and the
// convolutions' time within the step's.
TEST(BenchCli, LayersInBf16NameThePrecisionAndTheBf16Gemms) {
  if (!grasp::kernels::cpu_has_bf16()) GTEST_SKIP() << "this CPU has no AVX512_BF16: bench --precision bf16 cannot run here";
  const Scratch s("bench_layers_bf16");
  const CliRun r = grasp::testing::run_grasp(s, "bench --layers --quick --batch 1 --size 32 --precision bf16");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("precision bf16"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| conv2 | forward | gemm bf16 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| conv6 | forward | fft bf16 |"), std::string::npos) << "FFT products in bf16\n" << r.out;
  // conv6 is transposed: its input and weight gradients ran in one pass over the output gradient's tiles
  EXPECT_NE(r.out.find("| conv6 | weight grad | fft bf16, shared tiles |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("shared tiles: conv6's weight gradient ran in one pass with its input gradient"),
            std::string::npos) << r.out;
}

TEST(BenchCli, LayersProfileEveryConvolutionPassOfTheTrainingStep) {
  const Scratch s("bench_layers");
  const auto png = s.dir / "layers.png";
  const CliRun r = grasp::testing::run_grasp(s, "bench --layers --quick --batch 1 --size 32 --layers-png " + png.string());
  ASSERT_EQ(r.code, 0) << r.err;
  int rows = 0, forward = 0, input = 0, weight = 0;
  std::set<std::string> layers;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    static const std::regex row(R"(^\| ([a-z0-9_.+]+) \| (forward|input grad|weight grad) \| (gemm|fft|direct)(, shared tiles)? \| [0-9]+x.* \| ([0-9.]+) \| ([0-9.]+) \| )");
    if (!std::regex_search(line, m, row)) continue;
    ++rows;
    layers.insert(m[1]);
    forward += m[2] == "forward";
    input += m[2] == "input grad";
    weight += m[2] == "weight grad";
    if (m[1] == "conv1") EXPECT_NE(m[2], "input grad") << line;
  }
  // GI-NNet: conv1-3, five inception blocks of six convolutions, conv4-6 (transposed), the four
  // heads as one 4-channel convolution (dropout_conv2d with a mask per head).
  EXPECT_EQ(layers.size(), 3u + 5 * 6 + 3 + 1) << r.out;
  EXPECT_EQ(layers.count("pos_output+3"), 1u) << r.out;
  EXPECT_EQ(forward, static_cast<int>(layers.size()));
  EXPECT_EQ(weight, static_cast<int>(layers.size()));
  EXPECT_EQ(input, static_cast<int>(layers.size()) - 1);
  EXPECT_EQ(rows, forward + input + weight);
  std::smatch head;
  ASSERT_TRUE(std::regex_search(r.out, head, std::regex(R"(steps: ([0-9.e-]+) s \(convolutions ([0-9.e-]+) s, Adam ([0-9.e-]+) s\))"))) << r.out;
  EXPECT_GT(std::stod(head[2]), 0.0);
  EXPECT_LT(std::stod(head[2]) + std::stod(head[3]), std::stod(head[1]));
  for (const char* op : {"| batch_norm2d |", "| relu |", "| Adam |"}) EXPECT_NE(r.out.find(op), std::string::npos) << op;
  EXPECT_TRUE(fs::exists(png) && fs::file_size(png) > 1000);
}
