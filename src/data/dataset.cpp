// Dataset base: entry lookup, validation and the decode-once image cache.
#include "data/dataset.h"

#include <unordered_map>

#include "common/check.h"
#include "data/depth_validity.h"
#include "data/image_io.h"

namespace grasp::data {

const DatasetEntry& Dataset::entry(size_t i) const {
  GRASP_CHECK(i < entries_.size(), name(), " dataset: expected an index < ", entries_.size(), ", got ", i);
  return entries_[i];
}

std::vector<std::string> Dataset::ids() const {
  std::vector<std::string> out;
  out.reserve(entries_.size());
  for (const auto& e : entries_) out.push_back(e.id);
  return out;
}

size_t Dataset::index_of(const std::string& id) const {
  for (size_t i = 0; i < entries_.size(); ++i)
    if (entries_[i].id == id) return i;
  GRASP_FAIL(name(), " dataset at ", root_.string(), ": expected a known image id, got \"", id, "\"");
}

const std::vector<GraspRect>& Dataset::rects(size_t i) const {
  GRASP_CHECK(i < rects_.size(), name(), " dataset: expected an index < ", rects_.size(), ", got ", i);
  return rects_[i];
}

void Dataset::relabel(size_t i, std::vector<GraspRect> rects) {
  GRASP_CHECK(i < rects_.size(), name(), " dataset: expected an index < ", rects_.size(), ", got ", i);
  GRASP_CHECK(!rects.empty(), name(), " dataset: image ", entries_[i].id, ": expected at least one rectangle, got none");
  rects_[i] = std::move(rects);
}

size_t Dataset::total_rects() const {
  size_t n = 0;
  for (const auto& r : rects_) n += r.size();
  return n;
}

std::shared_ptr<const DecodedImages> Dataset::images(size_t i) const {
  const DatasetEntry& e = entry(i);
  return cache_.get(i, [&e, this] {
    DecodedImages d;
    std::string note;
    d.rgb = read_rgb_image(e.rgb, &note);
    if (!note.empty()) d.warnings.push_back(note);
    d.depth = read_depth_image(e.depth);
    GRASP_CHECK(d.rgb.size() == d.depth.size(), "dataset entry ", e.id, ": expected ", e.rgb.string(), " and ",
                e.depth.string(), " to have the same size, got ", d.rgb.cols, "x", d.rgb.rows, " and ", d.depth.cols,
                "x", d.depth.rows);
    note = repair_depth(d.depth, e.depth.string(), min_valid_depth_);
    if (!note.empty()) d.warnings.push_back(note);
    return d;
  });
}

void Dataset::set_min_valid_depth(double fraction) {
  GRASP_CHECK(fraction >= 0 && fraction <= 1, name(), " dataset: expected a minimum valid-depth fraction in [0, 1], got ",
              fraction);
  min_valid_depth_ = fraction;
}

void Dataset::validate_entries() const {
  GRASP_CHECK(!entries_.empty(), name(), " dataset: expected labelled images under ", root_.string(), ", found none");
  std::unordered_map<std::string, const DatasetEntry*> seen;
  for (const auto& e : entries_) {
    auto [it, inserted] = seen.emplace(e.id, &e);
    GRASP_CHECK(inserted, name(), " dataset: expected unique image ids, got \"", e.id, "\" twice (",
                it->second->labels.string(), " and ", e.labels.string(), ")");
    std::error_code ec;
    GRASP_CHECK(std::filesystem::is_regular_file(e.rgb, ec), name(), " dataset: expected the RGB image ",
                e.rgb.string(), " for ", e.labels.string(), ", got a missing file");
    GRASP_CHECK(std::filesystem::is_regular_file(e.depth, ec), name(), " dataset: expected the depth image ",
                e.depth.string(), " for ", e.labels.string(), ", got a missing file");
  }
}

}  // namespace grasp::data
