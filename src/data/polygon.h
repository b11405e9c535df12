// Polygon rasterisation with skimage.draw.polygon semantics (integer pixels inside or on the boundary).
#pragma once
#include <utility>
#include <vector>

#include "common/grasp.h"

namespace grasp::data {

// Where an integer point lies relative to a polygon (O'Rourke's ray-crossing test, as skimage).
enum class PointInPolygon { kOutside = 0, kInside = 1, kVertex = 2, kEdge = 3 };
PointInPolygon classify_point(const std::vector<PointRC>& polygon, double r, double c);

// The pixels (row, col) of skimage.draw.polygon(rows, cols, shape=(height, width)): the scan covers
// rows int(max(0, min r)) .. min(height - 1, ceil(max r)) and the same for columns; a pixel is kept
// when classify_point is not kOutside. height/width <= 0 means no shape (only negatives dropped).
std::vector<std::pair<int, int>> polygon_pixels(const std::vector<PointRC>& polygon, int height, int width);

// polygon_pixels of a rectangle's four corners.
std::vector<std::pair<int, int>> rect_pixels(const GraspRect& rect, int height, int width);

}  // namespace grasp::data
