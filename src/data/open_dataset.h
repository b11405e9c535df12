// One way to open a dataset folder for training, evaluation and data-info, and several folders as one.
#pragma once
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "data/dataset.h"

namespace grasp::data {

struct DatasetSpec {
  std::filesystem::path root;
  std::string kind = "auto";               // cornell | synthetic (Cornell layout) | jacquard | auto (from the layout)
  std::string jacquard_depth = "perfect";  // perfect | stereo
  size_t cache_bytes = size_t(1) << 30;    // decoded-image cache budget
  double min_valid_depth = kDefaultMinValidDepth;  // Dataset::set_min_valid_depth (0: the model reads no depth)
  bool load_negatives = false;  // Cornell layout: also read pcdNNNNcneg.txt (CornellDataset::negative_rects)
};

// Opens spec.root as spec.kind. Throws grasp::Error naming the folder and what was expected for a
// missing folder, an unknown kind or depth, or a folder without images of that kind.
std::unique_ptr<Dataset> open_dataset(const DatasetSpec& spec);

// Several datasets of one framing as one: the entries of parts[0] keep their ids and indices, the
// entries of part k > 0 follow, with ids "<folder name of part k>/<id>" (unique across parts).
class CombinedDataset : public Dataset {
 public:
  explicit CombinedDataset(std::vector<std::unique_ptr<Dataset>> parts);
  std::string name() const override { return parts_.front()->name(); }
  Framing framing() const override { return parts_.front()->framing(); }
  size_t first_part_size() const { return parts_.front()->size(); }

 private:
  std::vector<std::unique_ptr<Dataset>> parts_;
};

}  // namespace grasp::data
