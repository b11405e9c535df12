// The Cornell grasping dataset: DIR/*/pcdNNNN{r.png, d.tiff, cpos.txt, cneg.txt} (folders 01..10).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "data/dataset.h"

namespace grasp::data {

struct CornellOptions {
  std::string rgb_suffix = "r.png";    // pcdNNNN + suffix
  std::string depth_suffix = "d.tiff";  // pcdNNNN + suffix (made from the point cloud)
  bool load_negatives = false;          // also parse pcdNNNNcneg.txt (statistics only)
  size_t cache_bytes = 0;               // image cache budget; 0 = unlimited (885 images ~ 1.9 GB)
};

class CornellDataset : public Dataset {
 public:
  // Finds DIR/*/pcd*cpos.txt (and DIR/pcd*cpos.txt), sorted by path as the reference's sorted glob,
  // parses every positive rectangle file and checks the image files exist. Throws grasp::Error
  // naming the file (and line) for anything missing or malformed.
  explicit CornellDataset(const std::filesystem::path& root, CornellOptions options = {});

  std::string name() const override { return "cornell"; }
  Framing framing() const override { return Framing::kCropAroundGrasps; }

  // Negative rectangles (only when options.load_negatives; empty when the cneg file is absent or empty).
  const std::vector<GraspRect>& negative_rects(size_t i) const;
  // Positive rectangles dropped for NaN coordinates, over all files.
  size_t skipped_rects() const { return skipped_; }

 private:
  CornellOptions options_;
  size_t skipped_ = 0;
  std::vector<std::vector<GraspRect>> negatives_;
};

// The sorted label files of a Cornell tree (DIR/*/pcd*cpos.txt and DIR/pcd*cpos.txt).
std::vector<std::filesystem::path> find_cornell_label_files(const std::filesystem::path& root);

}  // namespace grasp::data
