// Listing a Cornell-layout folder's images with their label files, refusing anything outside it.
#include "label/image_folder.h"

#include <algorithm>
#include <regex>

#include "common/check.h"

namespace fs = std::filesystem;

namespace grasp::label {
namespace {

const std::regex& image_name() {
  static const std::regex re("pcd[0-9]{4}r\\.png");
  return re;
}

const std::regex& folder_name() {
  static const std::regex re("[A-Za-z0-9_-]{1,64}");
  return re;
}

// True when `p` resolves (through any symbolic links) to a path inside the canonical `root`.
bool inside(const fs::path& root, const fs::path& p) {
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(p, ec);
  if (ec) return false;
  const auto [r, q] = std::mismatch(root.begin(), root.end(), resolved.begin(), resolved.end());
  return r == root.end() && q != resolved.end();
}

}  // namespace

ImageFolder::ImageFolder(const fs::path& root) {
  std::error_code ec;
  GRASP_CHECK(fs::is_directory(root, ec), "--data: expected a folder of Cornell-layout images (pcdNNNNr.png), got '",
              root.string(), "'");
  root_ = fs::canonical(root);
  std::vector<std::pair<std::string, fs::path>> folders = {{"", root_}};
  for (const auto& sub : fs::directory_iterator(root_)) {
    const std::string name = sub.path().filename().string();
    if (!sub.is_directory() || !std::regex_match(name, folder_name())) continue;
    folders.emplace_back(name + "/", sub.path());
  }
  for (const auto& [prefix, dir] : folders) {
    for (const auto& f : fs::directory_iterator(dir)) {
      const std::string name = f.path().filename().string();
      if (!std::regex_match(name, image_name()) || !f.is_regular_file(ec)) continue;
      if (!inside(root_, f.path())) {
        ++skipped_outside_;
        continue;
      }
      const std::string stem = name.substr(0, 7);  // pcdNNNN
      LabelImage image;
      image.id = prefix + stem;
      image.rgb = f.path();
      const fs::path depth = dir / (stem + "d.tiff");
      if (fs::is_regular_file(depth, ec) && inside(root_, depth)) image.depth = depth;
      image.positive = dir / (stem + "cpos.txt");
      image.negative = dir / (stem + "cneg.txt");
      images_.push_back(image);
    }
  }
  std::sort(images_.begin(), images_.end(), [](const LabelImage& a, const LabelImage& b) { return a.id < b.id; });
  GRASP_CHECK(!images_.empty(), "--data: expected pcdNNNNr.png images in ", root.string(),
              " or its subfolders, found none", skipped_outside_ ? " inside it (some are links to files outside)" : "");
}

const LabelImage* ImageFolder::find(const std::string& id) const {
  const auto it = std::lower_bound(images_.begin(), images_.end(), id,
                                   [](const LabelImage& a, const std::string& b) { return a.id < b; });
  return it != images_.end() && it->id == id ? &*it : nullptr;
}

bool ImageFolder::labelled(const LabelImage& image) {
  std::error_code ec;
  return fs::is_regular_file(image.positive, ec);
}

bool ImageFolder::holds(const fs::path& file) const { return inside(root_, file); }

void ImageFolder::check_label_file(const fs::path& file) const {
  std::error_code ec;
  const fs::file_status s = fs::symlink_status(file, ec);
  if (!fs::exists(s)) {
    GRASP_CHECK(inside(root_, file.parent_path() / "x"), file.string(), ": expected a label file inside ", root_.string());
    return;
  }
  GRASP_CHECK(!fs::is_symlink(s), file.string(), ": expected a plain label file, got a symbolic link (grasp label reads "
              "and writes only the files of its folder)");
  GRASP_CHECK(fs::is_regular_file(s), file.string(), ": expected a plain label file, got something else");
  GRASP_CHECK(inside(root_, file), file.string(), ": expected a label file inside ", root_.string());
}

}  // namespace grasp::label
