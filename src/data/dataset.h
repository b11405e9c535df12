// A labelled RGB-D grasp dataset: sorted entries, their GT rectangles, and cached decoded images.
#pragma once
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/grasp.h"
#include "data/depth_validity.h"
#include "data/image_cache.h"

namespace grasp::data {

// How a sample's network input is framed from the source image.
enum class Framing {
  kCropAroundGrasps,  // Cornell: an output_size crop centred on the integer mean of all GT corners
  kResizeWhole,       // Jacquard: the whole image resized to output_size, no crop
};

// One image of a dataset: its id and the files it comes from.
struct DatasetEntry {
  std::string id;  // "pcd0100" (Cornell) or "<view>_<object>" (Jacquard)
  std::filesystem::path rgb, depth, labels;
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  Dataset(const Dataset&) = delete;
  Dataset& operator=(const Dataset&) = delete;

  virtual std::string name() const = 0;  // "cornell" or "jacquard"
  virtual Framing framing() const = 0;
  const std::filesystem::path& root() const { return root_; }

  size_t size() const { return entries_.size(); }
  const DatasetEntry& entry(size_t i) const;
  const std::string& id(size_t i) const { return entry(i).id; }
  std::vector<std::string> ids() const;
  // Index of `id`; throws grasp::Error naming the id and the dataset.
  size_t index_of(const std::string& id) const;

  // Positive GT rectangles of image i in source pixels (row, col), parsed when the dataset opened.
  const std::vector<GraspRect>& rects(size_t i) const;
  size_t total_rects() const;
  // Replaces image i's rectangles (self-training's pseudo-labels: the same images, other labels);
  // throws grasp::Error for an index out of range or no rectangle.
  void relabel(size_t i, std::vector<GraspRect> rects);
  // Labels dropped when the dataset opened because they cannot be a grasp ("FILE:LINE: why").
  const std::vector<std::string>& dropped_rects() const { return dropped_rects_; }

  // Decoded images of entry i (decoded once, then served from the memory cache; thread-safe). Missing
  // depth pixels are filled (DecodedImages::warnings says so); an image with fewer valid depth
  // pixels than min_valid_depth() is refused with grasp::Error naming the file and the fraction.
  std::shared_ptr<const DecodedImages> images(size_t i) const;
  // The valid-depth fraction below which images() refuses an image (default 1 %); 0 for a model
  // that reads no depth. Set it before the first images() call: cached images keep their check.
  void set_min_valid_depth(double fraction);
  double min_valid_depth() const { return min_valid_depth_; }
  ImageCache& cache() const { return cache_; }

 protected:
  explicit Dataset(std::filesystem::path root) : root_(std::move(root)) {}
  // Checks that ids are unique and every image file exists; call at the end of a constructor.
  void validate_entries() const;

  std::filesystem::path root_;
  std::vector<DatasetEntry> entries_;
  std::vector<std::vector<GraspRect>> rects_;
  std::vector<std::string> dropped_rects_;

 private:
  mutable ImageCache cache_;
  double min_valid_depth_ = kDefaultMinValidDepth;
};

}  // namespace grasp::data
