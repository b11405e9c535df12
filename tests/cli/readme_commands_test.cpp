// The README's quick commands run as written (those that need no training, no placeholder file and
// no hours): the page cannot go stale. Output files go to a scratch folder, ../shared to the shared folder.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "support/cli_run.h"
#include "support/shared.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::run_command;
using grasp::testing::Scratch;

// The `$G ...` commands of README.md's sh blocks, continuation lines joined, comments dropped.
std::vector<std::string> readme_commands() {
  std::ifstream in(fs::path(GRASP_SOURCE_DIR) / "README.md");
  std::vector<std::string> out;
  std::string line, pending;
  bool in_sh = false;
  while (std::getline(in, line)) {
    if (line.rfind("```", 0) == 0) {
      in_sh = line == "```sh";
      continue;
    }
    if (!in_sh) continue;
    const bool continued = !line.empty() && line.back() == '\\';
    pending += continued ? line.substr(0, line.size() - 1) : line;
    if (continued) continue;
    std::string cmd = pending;
    pending.clear();
    if (const size_t hash = cmd.find("  #"); hash != std::string::npos) cmd = cmd.substr(0, hash);
    if (cmd.rfind("$G ", 0) == 0) out.push_back(cmd);
  }
  return out;
}

// Commands that need a long run, ROS, or a file that is a placeholder (W.safetensors, pcd0100r.png
// without its folder, a training result) are not run here; every other one is.
bool runnable(const std::string& cmd) {
  for (const char* skip : {"$G train", "$G bench", "ros-node", "convert-pcd", "$G synth"})
    if (cmd.find(skip) != std::string::npos) return false;
  std::istringstream words(cmd);
  std::string previous;
  for (std::string w; words >> w; previous = w) {
    if (!w.empty() && w.front() == '"') w = w.substr(1, w.size() - 2);
    const bool output = previous == "--json" || previous == "--vis" || previous == "--out" || previous == "--sheet";
    const bool file = std::regex_search(w, std::regex(R"(\.(png|tiff|safetensors|yaml|pth|onnx|jpg)$)")) ||
                      w.find('/') != std::string::npos;
    if (!output && file && w.rfind("--", 0) != 0) {
      const fs::path p = w.rfind("../shared", 0) == 0 ? grasp::shared_dir() / w.substr(10) : fs::path(GRASP_SOURCE_DIR) / w;
      if (!fs::exists(p)) return false;
    }
  }
  return true;
}

}  // namespace

TEST(ReadmeCommands, TheQuickCommandsRunAsWritten) {
  GRASP_SHARED_FILE(shared, "data/cornell");
  Scratch s("readme");
  const std::vector<std::string> commands = readme_commands();
  ASSERT_GE(commands.size(), 10u) << "README.md: no $G commands found";
  int ran = 0;
  bool planned = false;
  for (std::string cmd : commands) {
    if (!runnable(cmd)) continue;
    SCOPED_TRACE(cmd);
    cmd = std::regex_replace(cmd, std::regex(R"(\.\./shared)"), grasp::shared_dir().string());
    cmd = std::regex_replace(cmd, std::regex(R"((--json|--vis|--out|--sheet) ([^ ]+))"), "$1 " + s.dir.string() + "/$2");
    cmd = std::string(GRASP_BINARY) + cmd.substr(2);
    const CliRun r = run_command(s, "cd " + std::string(GRASP_SOURCE_DIR) + " && " + cmd);
    EXPECT_EQ(r.code, 0) << r.err << r.out;
    ++ran;
    if (cmd.find(" predict ") != std::string::npos && cmd.find("--robot") != std::string::npos) {
      planned = true;
      EXPECT_NE(r.out.find("plan: ok"), std::string::npos) << r.out;
      EXPECT_NE(r.out.find("joint targets (rad; left_s0"), std::string::npos) << r.out;
    }
  }
  EXPECT_GE(ran, 5);
  EXPECT_TRUE(planned) << "README.md lost its predict --robot example";
}
