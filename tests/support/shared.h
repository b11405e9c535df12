// Test helpers for fixtures in the shared folder: skip when absent, fail when GRASP_REQUIRE_SHARED=1.
#pragma once
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/paths.h"

namespace grasp::testing {

inline bool shared_required() {
  const char* v = std::getenv("GRASP_REQUIRE_SHARED");
  return v && std::string(v) == "1";
}

}  // namespace grasp::testing

// Declares `const std::filesystem::path var = shared_path(rel)`; skips the test (or fails it under
// GRASP_REQUIRE_SHARED=1) when that file or folder does not exist.
#define GRASP_SHARED_FILE(var, rel)                                                              \
  const std::filesystem::path var = ::grasp::shared_path(rel);                                  \
  do {                                                                                           \
    if (!std::filesystem::exists(var)) {                                                         \
      if (::grasp::testing::shared_required())                                                   \
        FAIL() << "GRASP_REQUIRE_SHARED=1 but " << var << " is missing (set GRASP_SHARED_DIR)";   \
      GTEST_SKIP() << "shared fixture " << var << " not found (set GRASP_SHARED_DIR); skipping";  \
    }                                                                                            \
  } while (0)
