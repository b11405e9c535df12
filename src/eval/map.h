// A single-channel float image [rows, cols] (row-major): the type every eval stage works on.
#pragma once
#include <cstddef>
#include <vector>

#include "common/check.h"

namespace grasp::eval {

// A float32 map [rows, cols], row-major, element (r, c) at data[r * cols + c]. Built from raw
// network outputs (one [H, W] plane of a [N, 1, H, W] tensor) with Map::from.
struct Map {
  int rows = 0;
  int cols = 0;
  std::vector<float> data;  // [rows * cols]

  Map() = default;
  Map(int rows_, int cols_, float fill = 0.0f) : rows(rows_), cols(cols_), data(size_t(rows_) * cols_, fill) {
    GRASP_CHECK(rows_ >= 0 && cols_ >= 0, "Map: expected non-negative shape, got [", rows_, ", ", cols_, "]");
  }
  // Copies rows*cols floats from `values` (row-major [rows, cols]).
  static Map from(const float* values, int rows, int cols) {
    Map m(rows, cols);
    for (size_t i = 0; i < m.data.size(); ++i) m.data[i] = values[i];
    return m;
  }
  static Map from(const std::vector<float>& values, int rows, int cols) {
    GRASP_CHECK(values.size() == size_t(rows) * size_t(cols), "Map::from: expected ", size_t(rows) * cols,
                " values for shape [", rows, ", ", cols, "], got ", values.size());
    return from(values.data(), rows, cols);
  }

  float& at(int r, int c) { return data[size_t(r) * cols + c]; }
  float at(int r, int c) const { return data[size_t(r) * cols + c]; }
  bool same_shape(const Map& o) const { return rows == o.rows && cols == o.cols; }
  bool empty() const { return data.empty(); }
};

}  // namespace grasp::eval
