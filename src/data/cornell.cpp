// Cornell layout discovery and label parsing.
#include "data/cornell.h"

#include <algorithm>

#include "common/check.h"
#include "data/rect_io.h"

namespace grasp::data {
namespace {

const std::string kPositiveSuffix = "cpos.txt";

bool is_label_file(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  return name.size() > 3 + kPositiveSuffix.size() && name.rfind("pcd", 0) == 0 &&
         name.compare(name.size() - kPositiveSuffix.size(), kPositiveSuffix.size(), kPositiveSuffix) == 0;
}

void collect(const std::filesystem::path& dir, std::vector<std::filesystem::path>& out) {
  for (const auto& f : std::filesystem::directory_iterator(dir))
    if (f.is_regular_file() && is_label_file(f.path())) out.push_back(f.path());
}

}  // namespace

std::vector<std::filesystem::path> find_cornell_label_files(const std::filesystem::path& root) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::is_directory(root, ec), "cornell dataset: expected a directory, got ", root.string());
  std::vector<std::filesystem::path> files;
  collect(root, files);
  for (const auto& sub : std::filesystem::directory_iterator(root))
    if (sub.is_directory() && sub.path().filename().string().rfind('.', 0) != 0) collect(sub.path(), files);
  std::sort(files.begin(), files.end(), [](const auto& a, const auto& b) { return a.string() < b.string(); });
  return files;
}

CornellDataset::CornellDataset(const std::filesystem::path& root, CornellOptions options)
    : Dataset(root), options_(std::move(options)) {
  cache().set_capacity(options_.cache_bytes);
  for (const auto& labels : find_cornell_label_files(root)) {
    const std::string name = labels.filename().string();
    const std::string stem = name.substr(0, name.size() - kPositiveSuffix.size());  // "pcd0100"
    const auto dir = labels.parent_path();
    entries_.push_back({stem, dir / (stem + options_.rgb_suffix), dir / (stem + options_.depth_suffix), labels});
  }
  GRASP_CHECK(!entries_.empty(), "cornell dataset: expected pcd*cpos.txt files in ", root.string(),
              " or its subfolders, found none");
  validate_entries();
  for (const auto& e : entries_) {
    RectReport report;
    const std::optional<ImageDims> dims = read_declared_image_size(e.rgb);
    rects_.push_back(read_cornell_rects(e.labels, &report, dims ? &*dims : nullptr));
    skipped_ += report.nonfinite;
    dropped_rects_.insert(dropped_rects_.end(), report.dropped.begin(), report.dropped.end());
    GRASP_CHECK(!rects_.back().empty(), "cornell dataset: ", e.labels.string(),
                ": expected at least one usable rectangle (finite, of positive area, inside the image), got none",
                report.dropped.empty() ? "" : " (" + report.dropped.front() + ")");
    if (options_.load_negatives) {
      const auto neg = e.labels.parent_path() / (e.id + "cneg.txt");
      std::error_code ec;  // an absent or empty cneg file: no negatives (Cornell has empty ones, e.g. pcd0154)
      const bool any = std::filesystem::exists(neg) && std::filesystem::file_size(neg, ec) > 0 && !ec;
      negatives_.push_back(any ? read_cornell_rects(neg) : std::vector<GraspRect>{});
    }
  }
}

const std::vector<GraspRect>& CornellDataset::negative_rects(size_t i) const {
  GRASP_CHECK(options_.load_negatives, "cornell dataset: negative rectangles were not loaded (load_negatives)");
  GRASP_CHECK(i < negatives_.size(), "cornell dataset: expected an index < ", negatives_.size(), ", got ", i);
  return negatives_[i];
}

}  // namespace grasp::data
