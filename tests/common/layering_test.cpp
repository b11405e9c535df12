// The layering of src/: each area includes only the areas below it (README "Layout"), so there are
// no cycles, eval knows nothing of the robot, and the frame path shared by the CLI, the ROS node and
// Python lives in app. Read from the source tree's #include lines.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

// What each area may include besides itself.
const std::map<std::string, std::set<std::string>>& allowed() {
  static const std::map<std::string, std::set<std::string>> a = {
      {"common", {}},
      {"torch", {"common"}},
      {"autograd", {"common"}},
      {"nn", {"common", "torch", "autograd"}},
      {"data", {"common", "autograd"}},
      {"robot", {"common"}},
      {"eval", {"common", "torch", "autograd", "nn", "data"}},
      {"train", {"common", "autograd", "nn", "data", "eval"}},
      {"interop", {"common", "autograd", "nn"}},  // ONNX export (libonnx)
      {"bench", {"common", "autograd", "nn", "robot", "interop"}},
      {"app", {"common", "autograd", "nn", "data", "eval", "robot"}},
      {"rosnode", {"common", "autograd", "nn", "data", "eval", "robot", "app"}},
      {"label", {"common", "autograd", "nn", "data", "eval", "app"}},  // grasp label / suggest
      {"cli", {"common", "torch", "autograd", "nn", "data", "eval", "robot", "train", "bench", "app", "rosnode", "interop", "label"}},
      {"python", {"common", "torch", "autograd", "nn", "data", "eval", "robot", "train", "app"}},  // the ginnet module
  };
  return a;
}

// area -> the areas its files include, each with one file that does.
std::map<std::string, std::map<std::string, std::string>> includes(const fs::path& src) {
  std::map<std::string, std::map<std::string, std::string>> out;
  const std::regex include(R"re(#include "([a-z_]+)/)re");
  for (const auto& area : fs::directory_iterator(src)) {
    if (!area.is_directory()) continue;
    const std::string name = area.path().filename().string();
    out[name];
    for (const auto& f : fs::recursive_directory_iterator(area.path())) {
      const std::string ext = f.path().extension().string();
      if (!f.is_regular_file() || (ext != ".h" && ext != ".cpp")) continue;
      std::ifstream in(f.path());
      std::stringstream text;
      text << in.rdbuf();
      const std::string s = text.str();
      for (std::sregex_iterator it(s.begin(), s.end(), include), end; it != end; ++it) {
        const std::string to = (*it)[1];
        if (to != name && fs::is_directory(src / to)) out[name].emplace(to, fs::relative(f.path(), src).string());
      }
    }
  }
  return out;
}

}  // namespace

TEST(Layering, EachAreaIncludesOnlyTheAreasBelowIt) {
  const fs::path src = fs::path(GRASP_SOURCE_DIR) / "src";
  ASSERT_TRUE(fs::is_directory(src)) << src;
  const auto graph = includes(src);
  for (const auto& [area, deps] : graph) {
    const auto rule = allowed().find(area);
    ASSERT_NE(rule, allowed().end()) << "src/" << area << " is a new area: give it its place in the layering";
    for (const auto& [to, file] : deps)
      EXPECT_TRUE(rule->second.count(to)) << "src/" << file << " includes " << to << "/, which " << area
                                          << " may not depend on";
  }
}

// The rule table itself has no cycle (every area's allowed set is below it).
TEST(Layering, TheRulesHaveNoCycle) {
  std::map<std::string, int> state;  // 0 new, 1 on the path, 2 done
  std::function<bool(const std::string&)> acyclic = [&](const std::string& a) {
    if (state[a] == 1) return false;
    if (state[a] == 2) return true;
    state[a] = 1;
    for (const auto& b : allowed().at(a))
      if (!acyclic(b)) return false;
    state[a] = 2;
    return true;
  };
  for (const auto& [area, _] : allowed()) EXPECT_TRUE(acyclic(area)) << area;
  EXPECT_FALSE(allowed().at("eval").count("robot"));
  EXPECT_FALSE(allowed().at("robot").count("eval"));
}
