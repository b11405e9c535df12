// Reading and saving one image's labels (pcdNNNNcpos.txt / pcdNNNNcneg.txt) the way `grasp label` does:
// checked, atomic (temporary file + rename), the previous version kept as .bak, read back.
#pragma once
#include <string>
#include <vector>

#include "common/grasp.h"
#include "label/image_folder.h"

namespace grasp::label {

// An image's rectangles as the files hold them (corners as written, data::read_cornell_corners).
struct Labels {
  std::vector<GraspRect> positive, negative;
};

// At most this many rectangles of each kind in one save (a request body is size-limited too).
constexpr size_t kMaxRectsPerKind = 1000;

// The image's labels; an absent file is no rectangles. Throws grasp::Error for a label file that is
// malformed (file and line), a link, or outside the folder.
Labels read_labels(const ImageFolder& folder, const LabelImage& image);

// What a save did.
struct SaveResult {
  Labels written;            // read back from the files after the rename
  std::vector<std::string> backups;  // the .bak files made by this save (the first overwrite of a file)
  bool removed = false;      // no rectangles at all: the label files were removed (the image is unlabelled)
};

// Writes `labels` (grasp::Error, nothing written, when a rectangle is not finite, has no area, lies far
// outside the image, or there are negatives without a positive or more than kMaxRectsPerKind). Each
// file is written to a temporary beside it and renamed over it (a crash leaves the old file or the new
// one, never a part); a file that exists and has no .bak yet is first copied to FILE.bak; both new
// files are written and synced before either is renamed (cneg first, then cpos, the file grasp train
// reads), so a crash while writing leaves the image's old labels whole. Both are then read back
// and compared with what was meant (grasp::RuntimeFailure if they differ). Corners are written with
// data::kCornellDecimals decimals. Not thread-safe for one image: the caller serialises saves.
SaveResult save_labels(const ImageFolder& folder, const LabelImage& image, const Labels& labels);

}  // namespace grasp::label
