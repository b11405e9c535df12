// peak_local_max: maximum filter, strict threshold, border exclusion, sort, minimum spacing.
#include "eval/peaks.h"

#include <algorithm>
#include <cstdlib>

namespace grasp::eval {

namespace {

// 1-D running maximum along lines of n samples spaced `stride` apart, zero outside the line.
// Monotonic queue of indices into the zero-padded line (O(n) per line, exact).
void max_line(const float* in, float* out, int n, size_t stride, int radius, std::vector<int>& queue) {
  const auto value = [&](int padded_index) {  // padded index p <-> line index p - radius
    const int i = padded_index - radius;
    return (i < 0 || i >= n) ? 0.0f : in[size_t(i) * stride];
  };
  queue.assign(size_t(n + 2 * radius + 1), 0);
  size_t head = 0, tail = 0;  // queue[head, tail): indices with decreasing values
  for (int p = 0; p < n + 2 * radius; ++p) {
    const float v = value(p);
    while (tail > head && value(queue[tail - 1]) <= v) --tail;
    queue[tail++] = p;
    const int window_start = p - 2 * radius;  // window [p - 2r, p] is centred on line index p - 2r
    if (window_start < 0) continue;
    while (queue[head] < window_start) ++head;
    out[size_t(window_start) * stride] = value(queue[head]);
  }
}

}  // namespace

Map maximum_filter(const Map& image, int radius) {
  GRASP_CHECK(radius >= 0, "maximum_filter: expected radius >= 0, got ", radius);
  Map tmp(image.rows, image.cols), out(image.rows, image.cols);
  std::vector<int> queue;
  for (int c = 0; c < image.cols; ++c)
    max_line(image.data.data() + c, tmp.data.data() + c, image.rows, size_t(image.cols), radius, queue);
  for (int r = 0; r < image.rows; ++r)
    max_line(tmp.data.data() + size_t(r) * image.cols, out.data.data() + size_t(r) * image.cols, image.cols, 1, radius,
             queue);
  return out;
}

std::vector<Peak> peak_local_max(const Map& image, const PeakOptions& opts) {
  GRASP_CHECK(opts.min_distance >= 0, "peak_local_max: expected min_distance >= 0, got ", opts.min_distance);
  std::vector<Peak> candidates;
  if (image.empty()) return candidates;
  const float threshold = static_cast<float>(opts.threshold_abs);
  const int d = opts.min_distance;
  const int border = opts.exclude_border ? d : 0;

  if (image.data.size() == 1 || d == 0) {  // 1x1 footprint: every pixel above threshold
    for (int r = border; r < image.rows - border; ++r)
      for (int c = border; c < image.cols - border; ++c)
        if (image.at(r, c) > threshold) candidates.push_back({r, c, image.at(r, c)});
  } else {
    const Map local_max = maximum_filter(image, d);
    bool trivial = true;
    for (size_t i = 0; i < image.data.size() && trivial; ++i) trivial = image.data[i] == local_max.data[i];
    if (trivial) return {};
    for (int r = border; r < image.rows - border; ++r)
      for (int c = border; c < image.cols - border; ++c) {
        const float v = image.at(r, c);
        if (v == local_max.at(r, c) && v > threshold) candidates.push_back({r, c, v});
      }
  }
  std::stable_sort(candidates.begin(), candidates.end(), [](const Peak& a, const Peak& b) { return a.value > b.value; });

  std::vector<Peak> accepted;
  const size_t limit = opts.num_peaks > 0 ? size_t(opts.num_peaks) : candidates.size();
  for (const Peak& p : candidates) {
    if (accepted.size() >= limit) break;
    const bool too_close = std::any_of(accepted.begin(), accepted.end(), [&](const Peak& a) {
      return std::max(std::abs(a.r - p.r), std::abs(a.c - p.c)) < d;
    });
    if (!too_close) accepted.push_back(p);
  }
  return accepted;
}

}  // namespace grasp::eval
