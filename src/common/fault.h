// Fault injection for crash tests: GRASP_FAULT=FILENAME:N kills the process (SIGKILL) half-way
// through the N-th atomic write of a file named FILENAME. Unset (always, outside tests): no effect.
#pragma once
#include <filesystem>

namespace grasp {

// Called by write_file_atomic after half of `path`'s bytes are written to its temporary file.
void fault_point_mid_write(const std::filesystem::path& path);

}  // namespace grasp
