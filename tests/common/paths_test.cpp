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

TEST(ConfigPaths, RelativePathsAreRelativeToTheFileFolderAndVariablesExpand) {
  EXPECT_EQ(resolve_config_path("data", "configs"), fs::path("configs/data"));
  EXPECT_EQ(resolve_config_path("../runs/vq/best.safetensors", "configs"), fs::path("runs/vq/best.safetensors"));
  EXPECT_EQ(resolve_config_path("../runs/x", "/home/u/repo/configs"), fs::path("/home/u/repo/runs/x"));
  EXPECT_EQ(resolve_config_path("/abs/data", "configs"), fs::path("/abs/data"));  // absolute stays
  EXPECT_EQ(resolve_config_path("data", ""), fs::path("data"));                    // "" = working directory
  const ScopedEnv shared("GRASP_SHARED_DIR", "/srv/shared");
  const ScopedEnv other("GRASP_TEST_DATA", "../elsewhere");
  EXPECT_EQ(resolve_config_path("${GRASP_SHARED_DIR}/data/cornell", "configs"), fs::path("/srv/shared/data/cornell"));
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
  const ScopedEnv shared("GRASP_SHARED_DIR", "/srv/shared");
  EXPECT_EQ(portable_config_path("/srv/shared/data/cornell", "runs/a"), "${GRASP_SHARED_DIR}/data/cornell");
  EXPECT_EQ(portable_config_path("/srv/shared", "runs/a"), "${GRASP_SHARED_DIR}");
  EXPECT_EQ(portable_config_path("/srv/sharedness/x", "runs/a"), "/srv/sharedness/x");  // not inside: a prefix only
  EXPECT_EQ(portable_config_path("/opt/models/vq.safetensors", "runs/a"), "/opt/models/vq.safetensors");
  for (const std::string p : {"runs/vq/checkpoints/best.safetensors", "models/x.safetensors", "../other/data"}) {
    for (const std::string dir : {"runs/a", "docs/results/s/cells/c", "/tmp/run"}) {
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
