// Grasp-rectangle label files: Cornell pcdNNNNcpos/cneg.txt read and written (the one reader and the
// one writer of the format), and Jacquard *_grasps.txt read.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "common/grasp.h"
#include "common/image_header.h"

namespace grasp::data {

// What a label reader dropped. Cornell's NaN rows are counted only (the reference skips them too);
// every other drop is a line "FILE:LINE: why".
struct RectReport {
  size_t nonfinite = 0;
  std::vector<std::string> dropped;
};

// "" when `r` can be a grasp rectangle, else why not: an area below 1 square pixel, or a vertex more
// than one image side outside `image` (not checked when image is null).
std::string implausible_rect(const GraspRect& r, const ImageDims* image);

// Cornell rectangle file: one vertex "x y" per line (x = column, y = row), 4 lines per rectangle.
// Vertices become [row, col] = [round(y), round(x)] (round half to even, as Python's round).
// A rectangle with a NaN/inf coordinate is skipped (its 4 lines are still consumed), as the
// reference does. Throws grasp::Error naming the file and line for a line that is not two numbers,
// for a trailing incomplete rectangle, and naming the file when it holds no line at all.
// `report` (optional) receives what was dropped: the rectangles with NaN/inf coordinates, and those
// that cannot be a grasp (read_rects_report.h: zero area, or far outside `image` when given).
std::vector<GraspRect> read_cornell_rects(const std::filesystem::path& file, RectReport* report = nullptr,
                                          const ImageDims* image = nullptr);

// The Cornell file's rectangles as written, for tools that edit labels (`grasp label`): corners not
// rounded ({row = y, col = x}), in file order, none dropped for plausibility; a rectangle with a NaN/inf
// coordinate is skipped and counted in `nonfinite` (optional). An empty file (or only blank lines) is
// no rectangles. Throws grasp::Error naming the file and line as read_cornell_rects does.
std::vector<GraspRect> read_cornell_corners(const std::filesystem::path& file, size_t* nonfinite = nullptr);

// Cornell rectangle file text: one corner "x y" (column row) per line with `decimals` decimals, 4 lines
// per rectangle, in pts order; "" for none. read_cornell_corners reads it back to half the last
// decimal. Cornell's own files have at most 3 decimals (kCornellDecimals: what `grasp label` writes, so
// that a file it did not change reads back identical); synth and pseudo-label write 2.
constexpr int kCornellDecimals = 3;
std::string format_cornell_rects(const std::vector<GraspRect>& rects, int decimals = 2);

// Jacquard grasp file: one grasp per line "x;y;theta;w;h" (centre column/row in pixels, angle in
// degrees, opening w, jaw size h). Each becomes Grasp{centre (y, x), -theta * pi / 180, w, h}.to_rect().
// Throws grasp::Error naming the file and line for a malformed line, or the file when it is empty.
// Grasps that cannot be one (zero opening or jaw, far outside `image`) are dropped into `report`.
std::vector<GraspRect> read_jacquard_rects(const std::filesystem::path& file, RectReport* report = nullptr,
                                           const ImageDims* image = nullptr);

}  // namespace grasp::data
