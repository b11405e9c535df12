// What a file is, told by its first bytes, for errors that name it ("a PNG image, not a checkpoint").
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

namespace grasp {

// "a PNG image", "a JPEG image", "a TIFF image", "a gzip archive", "a zip archive", "a text file",
// "an empty file", or "" when the bytes match none of these.
std::string sniff_file_type(const uint8_t* bytes, size_t size);

}  // namespace grasp
