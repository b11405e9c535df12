// Locating the read-only shared data folder (GRASP_SHARED_DIR, default ../shared), and the path
// rules of configuration files (${VAR} expansion, file-relative paths).
#pragma once
#include <filesystem>
#include <string>

namespace grasp {

// The shared folder: $GRASP_SHARED_DIR if set, else "../shared" beside the working directory or
// one of its parents (up to 3 levels), else "../shared" beside the source tree the binary was built
// from, else "../shared".
std::filesystem::path shared_dir();

// shared_dir() / relative.
std::filesystem::path shared_path(const std::string& relative);

// A path as a configuration file writes it, made usable from the working directory: ${NAME} is
// replaced by the environment variable NAME (${GRASP_SHARED_DIR} by shared_dir() when it is not
// set; any other unset variable throws grasp::Error naming it); a path that starts with a variable
// is taken as the variable says, any other relative path is relative to `base` (the folder of the
// file it was written in; "" = the working directory). The result is lexically normal.
std::filesystem::path resolve_config_path(const std::string& text, const std::filesystem::path& base);

// The inverse for a file written in folder `dir`: a path under shared_dir() becomes
// ${GRASP_SHARED_DIR}/..., any other relative path becomes relative to `dir`; absolute paths stay.
std::string portable_config_path(const std::filesystem::path& path, const std::filesystem::path& dir);

}  // namespace grasp
