// Locating the read-only shared data folder (GRASP_SHARED_DIR, default ../shared).
#pragma once
#include <filesystem>
#include <string>

namespace grasp {

// The shared folder: $GRASP_SHARED_DIR if set, else "../shared" relative to the working directory,
// else "../shared" relative to the source tree (for tests run from build/).
std::filesystem::path shared_dir();

// shared_dir() / relative.
std::filesystem::path shared_path(const std::string& relative);

}  // namespace grasp
