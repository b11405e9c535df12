// The path rules of configuration files: ${VAR}, file-relative paths, and the portable form written back.
#include "common/paths.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>

#include "common/check.h"
#include "support/error_of.h"

namespace grasp {
namespace {

namespace fs = std::filesystem;

// Sets an environment variable for one scope (restored after).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) ::setenv(name, value, 1);
    else ::unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// Absolute test paths under the temporary folder (TMPDIR), never a machine's own layout; nothing is
// created there: the rules are lexical.
fs::path under_tmp(const std::string& rel) { return fs::temp_directory_path() / "grasp_paths_test" / rel; }

TEST(ConfigPaths, RelativePathsAreRelativeToTheFileFolderAndVariablesExpand) {
  EXPECT_EQ(resolve_config_path("data", "configs"), fs::path("configs/data"));
  EXPECT_EQ(resolve_config_path("../runs/vq/best.safetensors", "configs"), fs::path("runs/vq/best.safetensors"));
  EXPECT_EQ(resolve_config_path("../runs/x", under_tmp("repo/configs")), under_tmp("repo/runs/x"));
  EXPECT_EQ(resolve_config_path(under_tmp("data").string(), "configs"), under_tmp("data"));  // absolute stays
  EXPECT_EQ(resolve_config_path("data", ""), fs::path("data"));                    // "" = working directory
  const ScopedEnv shared("GRASP_SHARED_DIR", under_tmp("shared").c_str());
  const ScopedEnv other("GRASP_TEST_DATA", "../elsewhere");
  EXPECT_EQ(resolve_config_path("${GRASP_SHARED_DIR}/data/cornell", "configs"), under_tmp("shared/data/cornell"));
  // A path that starts with a variable is as the variable says (its relative value: the working directory).
  EXPECT_EQ(resolve_config_path("${GRASP_TEST_DATA}/cornell", "configs"), fs::path("../elsewhere/cornell"));
  EXPECT_EQ(resolve_config_path("sub/${GRASP_TEST_DATA}", "configs"), fs::path("configs/elsewhere"));  // later: file-relative
}

TEST(ConfigPaths, AnUnsetVariableOrAnUnclosedOneIsNamed) {
  const ScopedEnv unset("GRASP_TEST_UNSET", nullptr);
  const std::string e = testing::error_of([] { resolve_config_path("${GRASP_TEST_UNSET}/x", "c"); });
  EXPECT_NE(e.find("${GRASP_TEST_UNSET} is not set"), std::string::npos) << e;
  EXPECT_NE(testing::error_of([] { resolve_config_path("${HOME/x", "c"); }).find("no closing '}'"), std::string::npos);
}

TEST(ConfigPaths, UnsetSharedVariableIsTheSharedFolder) {
  const ScopedEnv unset("GRASP_SHARED_DIR", nullptr);
  EXPECT_EQ(resolve_config_path("${GRASP_SHARED_DIR}/data", "configs"), (shared_dir() / "data").lexically_normal());
}

TEST(ConfigPaths, WrittenPathsLoadBackToTheSamePathFromTheirFolder) {
  const ScopedEnv shared("GRASP_SHARED_DIR", under_tmp("shared").c_str());
  EXPECT_EQ(portable_config_path(under_tmp("shared/data/cornell"), "runs/a"), "${GRASP_SHARED_DIR}/data/cornell");
  EXPECT_EQ(portable_config_path(under_tmp("shared"), "runs/a"), "${GRASP_SHARED_DIR}");
  EXPECT_EQ(portable_config_path(under_tmp("sharedness/x"), "runs/a"), under_tmp("sharedness/x").string());  // a prefix only
  EXPECT_EQ(portable_config_path(under_tmp("models/vq.safetensors"), "runs/a"), under_tmp("models/vq.safetensors").string());
  for (const std::string p : {"runs/vq/checkpoints/best.safetensors", "models/x.safetensors", "../other/data"}) {
    for (const std::string dir : {std::string("runs/a"), std::string("docs/results/s/cells/c"), under_tmp("run").string()}) {
      SCOPED_TRACE(p + " in " + dir);
      const std::string written = portable_config_path(p, dir);
      const fs::path back = resolve_config_path(written, dir);
      EXPECT_EQ(fs::absolute(back).lexically_normal(), fs::absolute(p).lexically_normal()) << written;
    }
  }
  EXPECT_EQ(portable_config_path("runs/vq/best.safetensors", "runs/a"), "../vq/best.safetensors");
}

}  // namespace
}  // namespace grasp
