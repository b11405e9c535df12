// Locating the read-only shared data folder.
#include "common/paths.h"

#include <cstdlib>

namespace grasp {

std::filesystem::path shared_dir() {
  if (const char* env = std::getenv("GRASP_SHARED_DIR"); env && *env) return env;
  std::filesystem::path here = std::filesystem::current_path();
  for (int up = 0; up < 4; ++up) {
    std::filesystem::path candidate = here / "../shared";
    if (std::filesystem::exists(candidate / "README.md")) return std::filesystem::weakly_canonical(candidate);
    if (!here.has_parent_path() || here.parent_path() == here) break;
    here = here.parent_path();
  }
  return "../shared";
}

std::filesystem::path shared_path(const std::string& relative) { return shared_dir() / relative; }

}  // namespace grasp
