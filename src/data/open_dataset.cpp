// Dataset folders opened by kind, and the combined view over several folders.
#include "data/open_dataset.h"

#include "common/check.h"
#include "data/cornell.h"
#include "data/jacquard.h"

namespace grasp::data {

std::unique_ptr<Dataset> open_dataset(const DatasetSpec& spec) {
  namespace fs = std::filesystem;
  GRASP_CHECK(fs::is_directory(spec.root), "dataset: expected a dataset folder, got '", spec.root.string(), "'",
              fs::exists(spec.root) ? " (not a folder)" : " (no such folder)");
  std::string kind = spec.kind;
  if (kind == "auto") kind = find_cornell_label_files(spec.root).empty() ? "jacquard" : "cornell";
  std::unique_ptr<Dataset> ds;
  if (kind == "cornell" || kind == "synthetic") {
    CornellOptions o;
    o.cache_bytes = spec.cache_bytes;
    o.load_negatives = spec.load_negatives;
    ds = std::make_unique<CornellDataset>(spec.root, o);
  } else if (kind == "jacquard") {
    GRASP_CHECK(spec.jacquard_depth == "perfect" || spec.jacquard_depth == "stereo",
                "dataset: expected the Jacquard depth 'perfect' or 'stereo', got '", spec.jacquard_depth, "'");
    JacquardOptions o;
    o.depth = spec.jacquard_depth == "stereo" ? JacquardDepth::kStereo : JacquardDepth::kPerfect;
    o.cache_bytes = spec.cache_bytes;
    ds = std::make_unique<JacquardDataset>(spec.root, o);
  } else {
    GRASP_FAIL("dataset: expected the kind cornell, synthetic, jacquard or auto, got '", spec.kind, "'");
  }
  ds->set_min_valid_depth(spec.min_valid_depth);
  GRASP_CHECK(ds->size() > 0, "dataset: expected ", kind, " images under '", spec.root.string(),
              "' (Cornell: DIR/*/pcd*cpos.txt, Jacquard: DIR/*/*_grasps.txt), found none");
  return ds;
}

CombinedDataset::CombinedDataset(std::vector<std::unique_ptr<Dataset>> parts)
    : Dataset(parts.empty() ? std::filesystem::path() : parts.front()->root()), parts_(std::move(parts)) {
  GRASP_CHECK(!parts_.empty(), "CombinedDataset: expected at least one dataset, got none");
  for (size_t k = 0; k < parts_.size(); ++k) {
    const Dataset& p = *parts_[k];
    GRASP_CHECK(p.framing() == parts_.front()->framing(), "CombinedDataset: expected datasets of one framing, but ",
                p.root().string(), " (", p.name(), ") is framed unlike ", parts_.front()->root().string(), " (",
                parts_.front()->name(), ")");
    std::filesystem::path folder = p.root();
    if (folder.filename().empty()) folder = folder.parent_path();  // "DIR/"
    const std::string prefix = k == 0 ? "" : folder.filename().string() + "/";
    dropped_rects_.insert(dropped_rects_.end(), p.dropped_rects().begin(), p.dropped_rects().end());
    for (size_t i = 0; i < p.size(); ++i) {
      DatasetEntry e = p.entry(i);
      e.id = prefix + e.id;
      entries_.push_back(std::move(e));
      rects_.push_back(p.rects(i));
    }
  }
  validate_entries();
  set_min_valid_depth(parts_.front()->min_valid_depth());
}

}  // namespace grasp::data
