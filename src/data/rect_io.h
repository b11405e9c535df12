// Reading grasp-rectangle label files: Cornell pcdNNNNcpos/cneg.txt and Jacquard *_grasps.txt.
#pragma once
#include <filesystem>
#include <vector>

#include "common/grasp.h"

namespace grasp::data {

// Cornell rectangle file: one vertex "x y" per line (x = column, y = row), 4 lines per rectangle.
// Vertices become [row, col] = [round(y), round(x)] (round half to even, as Python's round).
// A rectangle with a NaN/inf coordinate is skipped (its 4 lines are still consumed), as the
// reference does. Throws grasp::Error naming the file and line for a line that is not two numbers,
// for a trailing incomplete rectangle, and naming the file when it holds no line at all.
// `skipped` (optional) receives the number of rectangles dropped for NaN/inf coordinates.
std::vector<GraspRect> read_cornell_rects(const std::filesystem::path& file, size_t* skipped = nullptr);

// Jacquard grasp file: one grasp per line "x;y;theta;w;h" (centre column/row in pixels, angle in
// degrees, opening w, jaw size h). Each becomes Grasp{centre (y, x), -theta * pi / 180, w, h}.to_rect().
// Throws grasp::Error naming the file and line for a malformed line, or the file when it is empty.
std::vector<GraspRect> read_jacquard_rects(const std::filesystem::path& file);

}  // namespace grasp::data
