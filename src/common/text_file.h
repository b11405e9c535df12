// Reading a whole text file, with the one error idiom when it cannot be read.
#pragma once
#include <filesystem>
#include <string>

namespace grasp {

// The file's bytes; throws grasp::Error "PATH: cannot read" when it cannot be opened.
std::string read_text_file(const std::filesystem::path& path);

}  // namespace grasp
