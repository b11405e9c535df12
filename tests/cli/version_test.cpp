// `grasp version`: prints the project version of CMakeLists.txt, the C++ standard and the build type.
#include <gtest/gtest.h>

#include <regex>
#include <string>

#include "support/cli_run.h"

using namespace grasp::testing;

namespace {

// The VERSION of `project(NAME VERSION X.Y.Z ...)` in the top-level CMakeLists.txt.
std::string cmake_project_version() {
  const std::string text = slurp(std::string(GRASP_SOURCE_DIR) + "/CMakeLists.txt");
  std::smatch m;
  return std::regex_search(text, m, std::regex(R"(project\(\s*\w+\s+VERSION\s+([0-9.]+))")) ? m[1].str() : "";
}

}  // namespace

TEST(VersionCli, PrintsTheProjectVersionStandardAndBuildType) {
  const std::string version = cmake_project_version();
  ASSERT_FALSE(version.empty()) << "no project(... VERSION ...) in CMakeLists.txt";
  // The test is compiled with the binary's flags: same standard, same NDEBUG.
#ifdef NDEBUG
  const std::string build = "release";
#else
  const std::string build = "debug";
#endif
  const std::string standard = "C++" + std::to_string(__cplusplus / 100 % 100);
  const Scratch s("version");
  const CliRun r = run_grasp(s, "version");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "grasp " + version + " (" + standard + ", " + build + ")\n");
  EXPECT_EQ(r.err, "");
}
