// Moving grasp rectangles and grasp maps by a similarity transform of the image plane.
#include "data/map_transform.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"

namespace grasp::data {

namespace {

// (x, y) about the centre, y up: the frame in which a counter-clockwise rotation is the usual one.
struct Centred {
  double x, y;
};

// The source of output pixel (r, c): the inverse of transform_point (unmirror, unshift, unscale, unrotate).
PointRC source_of(const PlaneTransform& t, int r, int c, int size) {
  const double mid = (size - 1) / 2.0, co = std::cos(t.rotation), si = std::sin(t.rotation);
  const double cc = t.flip ? (size - 1) - c : c;
  const Centred b{(cc - t.shift_c - mid) / t.scale, (mid - (r - t.shift_r)) / t.scale};
  const Centred a{b.x * co + b.y * si, -b.x * si + b.y * co};
  return {mid - a.y, a.x + mid};
}

}  // namespace

PointRC transform_point(const PlaneTransform& t, PointRC p, int size) {
  const double mid = (size - 1) / 2.0, co = std::cos(t.rotation), si = std::sin(t.rotation);
  const Centred a{p.c - mid, mid - p.r};
  const Centred b{t.scale * (a.x * co - a.y * si), t.scale * (a.x * si + a.y * co)};
  PointRC q{mid - b.y + t.shift_r, mid + b.x + t.shift_c};
  if (t.flip) q.c = (size - 1) - q.c;
  return q;
}

GraspRect transform_rect(const PlaneTransform& t, const GraspRect& rect, int size) {
  GraspRect out;
  for (size_t i = 0; i < 4; ++i) out.pts[i] = transform_point(t, rect.pts[i], size);
  return out;
}

std::vector<float> transform_grasp_maps(const std::vector<float>& maps, int size, const PlaneTransform& t,
                                        std::vector<float>* valid) {
  const size_t plane = static_cast<size_t>(size) * size;
  GRASP_CHECK(size > 0 && maps.size() == 4 * plane, "transform_grasp_maps: expected [4, ", size, ", ", size, "] = ",
              4 * plane, " values, got ", maps.size());
  GRASP_CHECK(t.scale > 0, "transform_grasp_maps: expected a positive scale, got ", t.scale);
  // The angle law: 2θ' = 2θ + 2φ, then a mirror negates sin 2θ'.
  const double c2 = std::cos(2 * t.rotation), s2 = std::sin(2 * t.rotation), mirror = t.flip ? -1.0 : 1.0;
  // Outside every grasp (and outside the plane) the maps hold what draw_targets leaves there:
  // pos 0, angle 0 (cos 2θ = 1, sin 2θ = 0), width 0.
  std::vector<float> out(4 * plane, 0.0f);
  std::fill(out.begin() + static_cast<long>(plane), out.begin() + static_cast<long>(2 * plane), 1.0f);
  if (valid) valid->assign(plane, 0.0f);
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      const PointRC from = source_of(t, r, c, size);
      const long sr = std::lround(from.r), sc = std::lround(from.c);
      if (sr < 0 || sc < 0 || sr >= size || sc >= size) continue;
      const size_t src = static_cast<size_t>(sr) * size + sc, dst = static_cast<size_t>(r) * size + c;
      const float pos = maps[src], cos2 = maps[plane + src], sin2 = maps[2 * plane + src], w = maps[3 * plane + src];
      out[dst] = pos;
      if (pos != 0) {
        out[plane + dst] = static_cast<float>(cos2 * c2 - sin2 * s2);
        out[2 * plane + dst] = static_cast<float>(mirror * (sin2 * c2 + cos2 * s2));
        out[3 * plane + dst] = static_cast<float>(std::min(1.0, w * t.scale));
      }
      if (valid) (*valid)[dst] = 1.0f;
    }
  return out;
}

std::vector<float> transform_planes(const std::vector<float>& planes, int channels, int size, const PlaneTransform& t) {
  const size_t plane = static_cast<size_t>(size) * size;
  GRASP_CHECK(size > 0 && channels > 0 && planes.size() == channels * plane, "transform_planes: expected [", channels,
              ", ", size, ", ", size, "] = ", channels * plane, " values, got ", planes.size());
  GRASP_CHECK(t.scale > 0, "transform_planes: expected a positive scale, got ", t.scale);
  std::vector<float> out(planes.size(), 0.0f);
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      const PointRC from = source_of(t, r, c, size);
      const double fr = std::floor(from.r), fc = std::floor(from.c);
      const double wr = from.r - fr, wc = from.c - fc;
      const long r0 = static_cast<long>(fr), c0 = static_cast<long>(fc);
      const size_t dst = static_cast<size_t>(r) * size + c;
      for (int k = 0; k < channels; ++k) {
        const float* src = planes.data() + k * plane;
        auto at = [&](long rr, long cc) -> double {
          return rr < 0 || cc < 0 || rr >= size || cc >= size ? 0.0 : src[static_cast<size_t>(rr) * size + cc];
        };
        const double v = (1 - wr) * ((1 - wc) * at(r0, c0) + wc * at(r0, c0 + 1)) +
                         wr * ((1 - wc) * at(r0 + 1, c0) + wc * at(r0 + 1, c0 + 1));
        out[k * plane + dst] = static_cast<float>(v);
      }
    }
  return out;
}

}  // namespace grasp::data
