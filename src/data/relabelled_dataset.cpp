// The relabelled view of a dataset: copies of its entries and labels, some labels replaced.
#include "data/relabelled_dataset.h"

#include "common/check.h"

namespace grasp::data {
namespace {

class RelabelledDataset final : public Dataset {
 public:
  RelabelledDataset(std::unique_ptr<Dataset> base, std::map<size_t, std::vector<GraspRect>> replaced)
      : Dataset(base->root()), name_(base->name()), framing_(base->framing()) {
    entries_.reserve(base->size());
    rects_.reserve(base->size());
    for (size_t i = 0; i < base->size(); ++i) {
      entries_.push_back(base->entry(i));
      rects_.push_back(base->rects(i));
    }
    dropped_rects_ = base->dropped_rects();
    set_min_valid_depth(base->min_valid_depth());
    for (auto& [i, rects] : replaced) {
      GRASP_CHECK(i < entries_.size(), "relabelled dataset: image index ", i, " out of range for ", entries_.size(), " images");
      GRASP_CHECK(!rects.empty(), "relabelled dataset: image ", entries_[i].id, ": expected at least one rectangle, got none");
      rects_[i] = std::move(rects);
    }
  }
  std::string name() const override { return name_; }
  Framing framing() const override { return framing_; }

 private:
  std::string name_;
  Framing framing_;
};

}  // namespace

std::unique_ptr<Dataset> relabelled(std::unique_ptr<Dataset> base, std::map<size_t, std::vector<GraspRect>> replaced) {
  GRASP_CHECK(base != nullptr, "relabelled dataset: no dataset given");
  return std::make_unique<RelabelledDataset>(std::move(base), std::move(replaced));
}

}  // namespace grasp::data
