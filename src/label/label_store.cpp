// Atomic, backed-up, read-back saves of Cornell label files.
#include "label/label_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/check.h"
#include "common/image_header.h"
#include "common/safetensors.h"
#include "data/rect_io.h"

namespace fs = std::filesystem;

namespace grasp::label {
namespace {

std::vector<GraspRect> read_if_present(const ImageFolder& folder, const fs::path& file) {
  folder.check_label_file(file);
  std::error_code ec;
  return fs::exists(file, ec) ? data::read_cornell_corners(file) : std::vector<GraspRect>{};
}

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  GRASP_RUNTIME_CHECK(in.good() || in.eof(), "cannot read ", file.string());
  return s.str();
}

void check_rects(const std::vector<GraspRect>& rects, const char* kind, const ImageDims* dims) {
  GRASP_CHECK(rects.size() <= kMaxRectsPerKind, "labels: expected at most ", kMaxRectsPerKind, " ", kind,
              " rectangles, got ", rects.size());
  for (size_t i = 0; i < rects.size(); ++i) {
    for (const PointRC& p : rects[i].pts)
      GRASP_CHECK(std::isfinite(p.r) && std::isfinite(p.c), "labels: ", kind, " rectangle ", i + 1,
                  ": expected finite corners, got x ", p.c, ", y ", p.r);
    const std::string why = data::implausible_rect(rects[i], dims);
    GRASP_CHECK(why.empty(), "labels: ", kind, " rectangle ", i + 1, ": expected a grasp rectangle, got ", why);
  }
}

// A file's new text written to FILE.tmpPID and synced (write_file_atomic's temporary, so a killed
// save's leftover is what remove_stale_temporaries removes), renamed over FILE by commit().
class StagedFile {
 public:
  StagedFile(fs::path file, const std::string& text) : file_(std::move(file)), tmp_(file_.string() + ".tmp" + std::to_string(::getpid())) {
    const int fd = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    GRASP_RUNTIME_CHECK(fd >= 0, "cannot write ", file_.string(), ": ", std::strerror(errno), " (creating ", tmp_.string(), ")");
    int err = write_with_fault_point(fd, file_, text.data(), text.size());  // GRASP_FAULT's hook
    if (err == 0 && ::fsync(fd) != 0) err = errno;
    ::close(fd);
    if (err != 0) {
      discard();
      GRASP_RUNTIME_FAIL("cannot write ", file_.string(), ": ", std::strerror(err), " (its previous contents are kept)");
    }
  }
  ~StagedFile() { discard(); }
  void commit() {
    std::error_code ec;
    fs::rename(tmp_, file_, ec);
    GRASP_RUNTIME_CHECK(!ec, "cannot write ", file_.string(), ": ", ec.message(), " (renaming ", tmp_.string(), ")");
    tmp_.clear();
  }

 private:
  void discard() {
    std::error_code ec;
    if (!tmp_.empty()) fs::remove(tmp_, ec);
  }
  fs::path file_, tmp_;
};

// FILE.bak made from the file's current contents when it is about to change and has none yet; returns
// the .bak made or "".
std::string back_up(const fs::path& file, const std::string& text) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return "";
  const std::string old = read_bytes(file);
  const fs::path bak = file.string() + ".bak";
  if (old == text || fs::exists(fs::symlink_status(bak, ec))) return "";
  write_file_atomic(bak, old.data(), old.size());
  return bak.string();
}

void sync_folder(const fs::path& dir) {  // makes the renames durable (best effort)
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

void remove_file(const fs::path& file, std::vector<std::string>& backups) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return;
  const fs::path bak = file.string() + ".bak";
  if (!fs::exists(fs::symlink_status(bak, ec))) {
    fs::rename(file, bak, ec);  // the removed labels are the backup
    GRASP_RUNTIME_CHECK(!ec, "cannot move ", file.string(), " to ", bak.string(), ": ", ec.message());
    backups.push_back(bak.string());
    return;
  }
  fs::remove(file, ec);
  GRASP_RUNTIME_CHECK(!ec, "cannot remove ", file.string(), ": ", ec.message());
}

bool same_corners(const std::vector<GraspRect>& a, const std::vector<GraspRect>& b) {
  if (a.size() != b.size()) return false;
  const double tol = 0.5 * std::pow(10.0, -data::kCornellDecimals) + 1e-9;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 4; ++k)
      if (std::abs(a[i].pts[k].r - b[i].pts[k].r) > tol || std::abs(a[i].pts[k].c - b[i].pts[k].c) > tol) return false;
  return true;
}

}  // namespace

Labels read_labels(const ImageFolder& folder, const LabelImage& image) {
  return {read_if_present(folder, image.positive), read_if_present(folder, image.negative)};
}

SaveResult save_labels(const ImageFolder& folder, const LabelImage& image, const Labels& labels) {
  const std::optional<ImageDims> dims = read_declared_image_size(image.rgb);
  check_rects(labels.positive, "positive", dims ? &*dims : nullptr);
  check_rects(labels.negative, "negative", dims ? &*dims : nullptr);
  GRASP_CHECK(!labels.positive.empty() || labels.negative.empty(), "labels: expected at least one positive rectangle "
              "with the ", labels.negative.size(), " negative ones (grasp train reads an image by its positive "
              "rectangles; save none at all to make the image unlabelled again)");
  folder.check_label_file(image.positive);
  folder.check_label_file(image.negative);
  SaveResult result;
  if (labels.positive.empty()) {
    remove_file(image.negative, result.backups);
    remove_file(image.positive, result.backups);
    result.removed = true;
    return result;
  }
  // Backups first, then both new files written and synced, then the two renames (cneg, then cpos):
  // a crash before the renames leaves both old files, the window after is two rename calls.
  const std::string neg_text = data::format_cornell_rects(labels.negative, data::kCornellDecimals);
  const std::string pos_text = data::format_cornell_rects(labels.positive, data::kCornellDecimals);
  for (const auto& [file, text] : {std::pair{&image.negative, &neg_text}, std::pair{&image.positive, &pos_text}})
    if (const std::string backup = back_up(*file, *text); !backup.empty()) result.backups.push_back(backup);
  StagedFile negative(image.negative, neg_text), positive(image.positive, pos_text);
  negative.commit();
  positive.commit();
  sync_folder(image.positive.parent_path());
  result.written = read_labels(folder, image);
  GRASP_RUNTIME_CHECK(same_corners(result.written.positive, labels.positive) &&
                          same_corners(result.written.negative, labels.negative),
                      "labels: ", image.positive.string(), " or ", image.negative.string(),
                      " read back differs from what was written");
  return result;
}

}  // namespace grasp::label
