// The declared size of a PNG, TIFF or JPEG read from its header, so a decompression bomb is refused before decoding.
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>

namespace grasp {

struct ImageDims {
  uint64_t width = 0, height = 0;
};

// Width and height as the file's header declares them (PNG IHDR, TIFF first IFD, JPEG SOFn), or
// nullopt for another format or a header too short to tell (the decoder then reports the file).
std::optional<ImageDims> read_declared_image_size(const std::filesystem::path& file);

// The largest image (width x height) a reader decodes: GRASP_MAX_IMAGE_PIXELS when set (a positive
// integer), else 2^27 (134 megapixels, a 16k x 8k image; Cornell images are 0.3, Jacquard's 1).
uint64_t max_image_pixels();

// Throws grasp::Error naming `file` and its declared size when it exceeds max_image_pixels() or
// declares a zero side; does nothing for a format read_declared_image_size does not know.
void check_image_size_before_decoding(const std::filesystem::path& file);

}  // namespace grasp
