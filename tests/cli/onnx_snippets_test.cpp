// The ONNX snippets of docs/checkpoints.md (C++/OpenCV, Python/cv2.dnn, JavaScript/onnxruntime-node), run as written on a real image.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <regex>

#include "autograd/grad_mode.h"
#include "nn/checkpoint.h"
#include "support/cli_run.h"
#include "support/node.h"
#include "support/scratch.h"
#include "support/shared.h"

using namespace grasp;
using grasp::testing::CliRun;
using grasp::testing::run_command;
using grasp::testing::Scratch;
using grasp::testing::slurp;

namespace {

const std::string kModel = std::string(GRASP_SOURCE_DIR) + "/models/ginnet_cornell75.safetensors";

// The fenced block after the docs/checkpoints.md line "<!-- snippet: NAME -->".
std::string readme_snippet(const std::string& name) {
  const std::string readme = slurp(std::string(GRASP_SOURCE_DIR) + "/docs/checkpoints.md");
  const std::string marker = "<!-- snippet: " + name + " -->";
  const size_t at = readme.find(marker);
  if (at == std::string::npos) return "";
  const size_t open = readme.find("```", at);
  const size_t body = readme.find('\n', open) + 1;
  const size_t close = readme.find("\n```", body);
  return readme.substr(body, close - body + 1);
}

void write_text(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

struct Peak {
  double value = NAN;
  int row = -1, col = -1;
};

// "pos max V at row R col C" in a snippet's output.
Peak parse_peak(const std::string& out) {
  std::smatch m;
  Peak p;
  if (std::regex_search(out, m, std::regex(R"(pos max ([-0-9.eE+]+) at row (\d+) col (\d+))"))) {
    p.value = std::stod(m[1]);
    p.row = std::stoi(m[2]);
    p.col = std::stoi(m[3]);
  }
  return p;
}

// Exports the model, writes a real image's network input with `grasp predict --save-input`, and
// returns our own pos map for that input.
std::vector<float> prepare(const Scratch& s, const std::filesystem::path& rgb, const std::filesystem::path& depth) {
  const CliRun e = run_command(s, std::string(GRASP_BINARY) + " export --checkpoint " + kModel + " --onnx " +
                                      (s.dir / "model.onnx").string());
  EXPECT_EQ(e.code, 0) << e.err;
  const CliRun p = run_command(s, std::string(GRASP_BINARY) + " predict --checkpoint " + kModel + " --rgb " + rgb.string() +
                                      " --depth " + depth.string() + " --crop center --save-input " + (s.dir / "x.f32").string());
  EXPECT_EQ(p.code, 0) << p.err;
  std::vector<float> x(4 * 224 * 224);
  std::ifstream in(s.dir / "x.f32", std::ios::binary);
  in.read(reinterpret_cast<char*>(x.data()), static_cast<std::streamsize>(x.size() * sizeof(float)));
  EXPECT_EQ(in.gcount(), static_cast<std::streamsize>(x.size() * sizeof(float))) << "x.f32 size";
  auto model = nn::load_model(kModel);
  model->eval();
  ag::NoGradGuard ng;
  return model->forward(ag::Tensor::from_vector({1, 4, 224, 224}, x)).pos.to_vector();
}

// The snippet's printed peak is our forward's: the same maximum, at a pixel where ours is maximal.
::testing::AssertionResult same_peak(const std::string& out, const std::vector<float>& pos) {
  const Peak p = parse_peak(out);
  if (p.row < 0 || p.row >= 224 || p.col < 0 || p.col >= 224)
    return ::testing::AssertionFailure() << "no peak inside the map printed: " << out;
  const float ours_max = *std::max_element(pos.begin(), pos.end());
  if (std::abs(p.value - ours_max) > 1e-4)
    return ::testing::AssertionFailure() << "peak " << p.value << ", ours " << ours_max;
  if (std::abs(pos[p.row * 224 + p.col] - ours_max) > 1e-4)
    return ::testing::AssertionFailure() << "at row " << p.row << " col " << p.col << " ours is "
                                         << pos[p.row * 224 + p.col] << ", not our maximum " << ours_max;
  return ::testing::AssertionSuccess();
}

#define SNIPPET_INPUTS                                             \
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");         \
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff")

}  // namespace

TEST(OnnxSnippets, CppWithOpenCv) {
  SNIPPET_INPUTS;
  const std::string code = readme_snippet("onnx-cpp");
  ASSERT_FALSE(code.empty()) << "docs/checkpoints.md has no onnx-cpp snippet";
  Scratch s("snippet_cpp");
  const auto pos = prepare(s, rgb, depth);
  write_text(s.dir / "run_onnx.cpp", code);
  const CliRun build = run_command(s, "g++ -std=c++17 -O1 " + (s.dir / "run_onnx.cpp").string() +
                                          " $(pkg-config --cflags --libs opencv4) -o " + (s.dir / "run_onnx").string());
  ASSERT_EQ(build.code, 0) << build.err;
  const CliRun r = run_command(s, (s.dir / "run_onnx").string() + " " + (s.dir / "model.onnx").string() + " " +
                                      (s.dir / "x.f32").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(same_peak(r.out, pos)) << "C++ snippet";
}

TEST(OnnxSnippets, PythonWithCv2Dnn) {
  SNIPPET_INPUTS;
  const std::string code = readme_snippet("onnx-python");
  ASSERT_FALSE(code.empty()) << "docs/checkpoints.md has no onnx-python snippet";
  Scratch s("snippet_py");
  const auto pos = prepare(s, rgb, depth);
  write_text(s.dir / "run_onnx.py", code);
  // Debian's interpreter, where python3-opencv is installed (a PATH python may lack cv2).
  const CliRun r = run_command(s, "/usr/bin/python3 " + (s.dir / "run_onnx.py").string() + " " +
                                      (s.dir / "model.onnx").string() + " " + (s.dir / "x.f32").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(same_peak(r.out, pos)) << "Python snippet";
}

TEST(OnnxSnippets, JavaScriptWithOnnxRuntime) {
  if (!grasp::testing::node_installed()) GTEST_SKIP() << "node is not installed";
  SNIPPET_INPUTS;
  const std::string code = readme_snippet("onnx-js");
  ASSERT_FALSE(code.empty()) << "docs/checkpoints.md has no onnx-js snippet";
  Scratch s("snippet_js");
  const auto pos = prepare(s, rgb, depth);
  write_text(s.dir / "run_onnx.js", code);
  const std::string modules = grasp::testing::node_modules();
  const CliRun r = run_command(s, "NODE_PATH='" + modules + "' node " + (s.dir / "run_onnx.js").string() + " " +
                                      (s.dir / "model.onnx").string() + " " + (s.dir / "x.f32").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(same_peak(r.out, pos)) << "JavaScript snippet";
}

TEST(OnnxSnippets, APeakFromAnotherInputIsNotOurs) {
  // The check can fail: our pos map of a zero input against the snippet-style peak of the real one.
  SNIPPET_INPUTS;
  Scratch s("snippet_neg");
  const auto pos = prepare(s, rgb, depth);
  auto model = nn::load_model(kModel);
  model->eval();
  ag::NoGradGuard ng;
  const auto zero_pos = model->forward(ag::Tensor::zeros({1, 4, 224, 224})).pos.to_vector();
  const auto best = std::max_element(pos.begin(), pos.end()) - pos.begin();
  char line[128];
  std::snprintf(line, sizeof line, "pos max %.7g at row %ld col %ld", pos[best], best / 224, best % 224);
  EXPECT_TRUE(same_peak(line, pos));
  EXPECT_FALSE(same_peak(line, zero_pos));
}
