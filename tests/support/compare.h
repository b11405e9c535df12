// The one element-wise comparison of the tests: largest absolute difference of two value vectors.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace grasp::testing {

// Index of the largest |a[i] - b[i]| (computed in double); a NaN difference counts as the largest.
// 0 for empty vectors; callers check sizes with max_abs_diff first.
template <class A, class B>
size_t index_of_max_abs_diff(const std::vector<A>& a, const std::vector<B>& b) {
  size_t at = 0;
  double worst = -1;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    const double d = std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i]));
    if (std::isnan(d)) return i;
    if (d > worst) worst = d, at = i;
  }
  return at;
}

// max_i |a[i] - b[i]| in double. Infinity when the sizes differ or any difference is NaN, so that
// `EXPECT_LT(max_abs_diff(a, b), tol)` fails instead of passing on a length mismatch or a NaN.
template <class A, class B>
double max_abs_diff(const std::vector<A>& a, const std::vector<B>& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i]));
    if (std::isnan(d)) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, d);
  }
  return worst;
}

}  // namespace grasp::testing
