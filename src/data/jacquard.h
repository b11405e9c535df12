// The Jacquard dataset: DIR/<object>/<view>_<object>_{RGB.png, perfect_depth.tiff, grasps.txt}.
#pragma once
#include <filesystem>
#include <string>

#include "data/dataset.h"

namespace grasp::data {

enum class JacquardDepth { kPerfect, kStereo };  // _perfect_depth.tiff or _stereo_depth.tiff

struct JacquardOptions {
  JacquardDepth depth = JacquardDepth::kPerfect;
  size_t cache_bytes = 0;  // image cache budget; 0 = unlimited (1024 x 1024 images: 7 MB each)
};

class JacquardDataset : public Dataset {
 public:
  // Finds DIR/*/*_grasps.txt sorted by path (the reference's glob), parses every grasp file
  // (x;y;theta;w;h -> rectangles, angle -theta) and checks the image files exist.
  explicit JacquardDataset(const std::filesystem::path& root, JacquardOptions options = {});

  std::string name() const override { return "jacquard"; }
  Framing framing() const override { return Framing::kResizeWhole; }

 private:
  JacquardOptions options_;
};

}  // namespace grasp::data
