// Jacquard layout discovery and grasp parsing.
#include "data/jacquard.h"

#include <algorithm>
#include <vector>

#include "common/check.h"
#include "data/rect_io.h"

namespace grasp::data {

JacquardDataset::JacquardDataset(const std::filesystem::path& root, JacquardOptions options)
    : Dataset(root), options_(options) {
  cache().set_capacity(options_.cache_bytes);
  std::error_code ec;
  GRASP_CHECK(std::filesystem::is_directory(root, ec), "jacquard dataset: expected a directory, got ", root.string());
  const std::string suffix = "_grasps.txt";
  std::vector<std::filesystem::path> files;
  for (const auto& sub : std::filesystem::directory_iterator(root)) {
    if (!sub.is_directory() || sub.path().filename().string().rfind('.', 0) == 0) continue;
    for (const auto& f : std::filesystem::directory_iterator(sub.path())) {
      const std::string name = f.path().filename().string();
      if (f.is_regular_file() && name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
        files.push_back(f.path());
    }
  }
  std::sort(files.begin(), files.end(), [](const auto& a, const auto& b) { return a.string() < b.string(); });
  GRASP_CHECK(!files.empty(), "jacquard dataset: expected */*_grasps.txt files under ", root.string(), ", found none");
  const std::string depth_suffix =
      options_.depth == JacquardDepth::kPerfect ? "_perfect_depth.tiff" : "_stereo_depth.tiff";
  for (const auto& labels : files) {
    const std::string name = labels.filename().string();
    const std::string prefix = name.substr(0, name.size() - suffix.size());  // "<view>_<object>"
    const auto dir = labels.parent_path();
    entries_.push_back({prefix, dir / (prefix + "_RGB.png"), dir / (prefix + depth_suffix), labels});
  }
  validate_entries();
  for (const auto& e : entries_) {
    RectReport report;
    const std::optional<ImageDims> dims = read_declared_image_size(e.rgb);
    rects_.push_back(read_jacquard_rects(e.labels, &report, dims ? &*dims : nullptr));
    dropped_rects_.insert(dropped_rects_.end(), report.dropped.begin(), report.dropped.end());
    GRASP_CHECK(!rects_.back().empty(), "jacquard dataset: ", e.labels.string(),
                ": expected at least one usable grasp (of positive size, inside the image), got none",
                report.dropped.empty() ? "" : " (" + report.dropped.front() + ")");
  }
}

}  // namespace grasp::data
