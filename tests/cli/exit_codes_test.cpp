// The exit-code table (README "Exit codes"): 0 success, 1 usage, 2 bad input, 3 runtime failure,
// 130 interrupted (TrainCrash.SigintStopsCleanlyAndResumes) — checked for every subcommand.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "support/cli_run.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;

// The subcommand names `grasp --help` lists.
std::vector<std::string> subcommands(const Scratch& s) {
  const CliRun help = run_grasp(s, "--help");
  EXPECT_EQ(help.code, 0);
  std::vector<std::string> names;
  std::istringstream in(help.out);
  bool listing = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Subcommands:", 0) == 0) { listing = true; continue; }
    if (!listing || line.size() < 3 || line[0] != ' ') continue;
    std::istringstream words(line);
    std::string name;
    words >> name;
    names.push_back(name);
  }
  return names;
}

// The last line of `s` (a command may report progress before it fails).
std::string last_line(const std::string& s) {
  const std::string t = s.substr(0, s.find_last_not_of('\n') + 1);
  const size_t at = t.rfind('\n');
  return at == std::string::npos ? t : t.substr(at + 1);
}

}  // namespace

TEST(ExitCodes, EverySubcommandExitsOneOnAUsageError) {
  Scratch s("exit_usage");
  const std::vector<std::string> names = subcommands(s);
  ASSERT_GE(names.size(), 18u);
  for (const std::string& name : names) {
    const CliRun r = run_grasp(s, name + " --no-such-option");
    EXPECT_EQ(r.code, 1) << name << ": " << r.err;
    EXPECT_FALSE(r.err.empty()) << name;  // CLI11 names the unknown or the missing required option
    EXPECT_EQ(run_grasp(s, name + " --help").code, 0) << name;
  }
  EXPECT_EQ(run_grasp(s, "no-such-command").code, 1);
}

// Each subcommand given a file that does not exist or a value it cannot use: exit 2, one line.
TEST(ExitCodes, EverySubcommandExitsTwoOnBadInput) {
  Scratch s("exit_bad_input");
  const std::string none = (s.dir / "none").string();
  const std::string robot = std::string(GRASP_SOURCE_DIR) + "/configs/robots/baxter_left.yaml";
  const std::string camera = std::string(GRASP_SOURCE_DIR) + "/configs/cameras/realsense_d435_640x480_metres.yaml";
  const std::string model = std::string(GRASP_SOURCE_DIR) + "/models/ginnet_cornell75.safetensors";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"bench", "bench --only nosuch"},
      {"convert-pcd", "convert-pcd " + none},
      {"curves", "curves " + none + " --out " + (s.dir / "c.png").string()},
      {"cv-report", "cv-report " + none + " --folds 3"},
      {"data-info", "data-info --data " + none},
      {"depth-fill-eval", "depth-fill-eval --data " + none},
      {"eval", "eval --checkpoint " + none + ".safetensors --data " + none},
      {"export", "export --checkpoint " + none + ".safetensors --weights " + (s.dir / "w.safetensors").string()},
      {"export", "export --checkpoint " + model + " --onnx " + (s.dir / "m.onnx").string() + " --opset 12"},
      {"export", "export --checkpoint " + model + " --onnx " + (s.dir / "m.onnx").string() + " --weights " +
                     (s.dir / "w.safetensors").string()},
      {"fk", "fk --robot " + robot + " --q 0,0"},
      {"forward", "forward --checkpoint " + none + ".safetensors --input " + none + " --out " + none},
      {"ik", "ik --robot " + robot + " --pose 1,2,3"},
      {"ik-bench", "ik-bench --robot " + none + ".yaml"},
      {"import-torch", "import-torch " + none + ".pt --out " + (s.dir / "w.safetensors").string()},
      {"info", "info --arch nosuchnet"},
      {"label", "label --data " + none},
      {"plan", "plan --robot " + robot + " --camera " + camera + " --grasp 1,2 --depth " + none},
      {"predict", "predict --checkpoint " + none + ".safetensors --rgb " + none},
      {"pseudo-label", "pseudo-label --checkpoint " + model + " --data " + none + " --out " + (s.dir / "pl").string()},
      // Built with ROS: the missing checkpoint; built without: the command says so. Both exit 2.
      {"ros-node", "ros-node --checkpoint " + none + ".safetensors --robot " + robot + " --camera " + camera},
      {"reconstruct", "reconstruct --checkpoint " + none + ".safetensors --data " + none + " --out " + none + ".jpg"},
      {"suggest", "suggest --checkpoint " + model + " --data " + none},
      {"sweep-report", "sweep-report " + none},
      {"synth", "synth --out " + (s.dir / "synth").string() + " --n 0"},
      {"train", "train " + none + ".yaml"},
  };
  std::set<std::string> covered;
  for (const auto& [name, args] : cases) {
    const CliRun r = run_grasp(s, args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.err;
    EXPECT_EQ(last_line(r.err).rfind("grasp: error: ", 0), 0u) << args << ": " << r.err;
    EXPECT_EQ(r.err.find("grasp: error: "), r.err.rfind("grasp: error: ")) << "one error line: " << r.err;
    covered.insert(name);
  }
  // Every subcommand that reads input is covered; `version` reads none.
  for (const std::string& name : subcommands(s))
    EXPECT_TRUE(covered.count(name) || name == "version") << name << " has no bad-input case here";
}

TEST(ExitCodes, ARuntimeFailureExitsThree) {
  Scratch s("exit_runtime");
  const std::string robot = std::string(GRASP_SOURCE_DIR) + "/configs/robots/baxter_left.yaml";
  CliRun r = run_grasp(s, "ik --robot " + robot + " --pose 2.5,0,0,0,0,0,1 --budget-ms 2");  // out of reach
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("unreachable"), std::string::npos) << r.err;
  // An output that cannot be written (a folder where the file should go) is an I/O failure.
  fs::create_directories(s.dir / "taken.json");
  r = run_grasp(s, "bench --only gemm --quick --json " + (s.dir / "taken.json").string());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("taken.json"), std::string::npos) << r.err;
}

TEST(ExitCodes, SuccessExitsZero) {
  Scratch s("exit_ok");
  EXPECT_EQ(run_grasp(s, "version").code, 0);
  EXPECT_EQ(run_grasp(s, "--version").code, 0);
  EXPECT_EQ(run_grasp(s, "info --arch ggcnn --input-size 48").code, 0);
}
