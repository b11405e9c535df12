// The images of a Cornell-layout folder that `grasp label` and `grasp suggest` work on, each with the
// paths of its label files; the only way a request's image id becomes a path (ids are looked up,
// never joined onto DIR), so nothing outside DIR is read or written.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace grasp::label {

// One image: DIR[/SUB]/pcdNNNNr.png with its optional pcdNNNNd.tiff and its label files.
struct LabelImage {
  std::string id;                         // "SUB/pcdNNNN" (or "pcdNNNN" directly in DIR)
  std::filesystem::path rgb, depth;       // depth: empty when there is no pcdNNNNd.tiff
  std::filesystem::path positive, negative;  // pcdNNNNcpos.txt / pcdNNNNcneg.txt (may not exist yet)
};

class ImageFolder {
 public:
  // Lists DIR/pcdNNNNr.png and DIR/SUB/pcdNNNNr.png (SUB: letters, digits, '_' and '-'), sorted by id.
  // Skips (and counts in skipped_outside) images whose file, or folder, resolves outside DIR through a
  // symbolic link. Throws grasp::Error when DIR is not a folder or holds no such image.
  explicit ImageFolder(const std::filesystem::path& root);

  const std::filesystem::path& root() const { return root_; }  // canonical
  const std::vector<LabelImage>& images() const { return images_; }
  size_t skipped_outside() const { return skipped_outside_; }

  // The image of that id, or nullptr: an id is one of the listed ones, spelled exactly ("../x",
  // "/etc/passwd", "01/../01/pcd0100" are none of them).
  const LabelImage* find(const std::string& id) const;

  // True when the image has a positive label file (what makes it labelled for grasp train).
  static bool labelled(const LabelImage& image);

  // True when `file` resolves (through any symbolic links) to a path inside DIR.
  bool holds(const std::filesystem::path& file) const;

  // Throws grasp::Error unless `file` is a plain file (not a symbolic link, not a folder) inside DIR
  // or absent: what a label file must be before it is read or written.
  void check_label_file(const std::filesystem::path& file) const;

 private:
  std::filesystem::path root_;
  std::vector<LabelImage> images_;
  size_t skipped_outside_ = 0;
};

}  // namespace grasp::label
