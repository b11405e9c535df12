// The depth view of `grasp label`'s page: a depth image as a colour picture (near bright, far dark).
#pragma once
#include <filesystem>
#include <string>

namespace grasp::label {

// pcdNNNNd.tiff (data::read_depth_image) as PNG bytes: the finite depths stretched between their 2nd
// and 98th percentiles onto OpenCV's viridis colour map (near = yellow), missing pixels black.
std::string depth_view_png(const std::filesystem::path& depth_file);

}  // namespace grasp::label
