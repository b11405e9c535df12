// The grasp maps' transformation law: the maps of transformed rectangles equal the transformed maps
// (angle maps included) for rotations, flips, shifts, scales and their compositions.
#include <gtest/gtest.h>

#include <cmath>

#include "common/check.h"
#include "data/map_transform.h"
#include "data/targets.h"

using namespace grasp;
using namespace grasp::data;

namespace {

constexpr int kSize = 128;

GraspRect rect_at(double r, double c, double angle, double length, double width) {
  Grasp g;
  g.center = {r, c};
  g.angle = angle;
  g.length = length;
  g.width = width;
  return g.to_rect();
}

// Two grasps of different angles, well inside the plane, wide enough that a pixel of rounding at
// their edges is a small part of them (regions: a third of the length along the axis x the width).
std::vector<GraspRect> scene() { return {rect_at(52, 50, 0.35, 66, 34), rect_at(78, 80, -1.1, 57, 30)}; }

struct Agreement {
  double iou = 0;        // of the pos > 0.5 regions
  double max_angle = 0;  // largest |cos 2θ| or |sin 2θ| difference where both are grasp pixels
  double max_width = 0;
  int both = 0;
};

Agreement compare(const std::vector<float>& a, const std::vector<float>& b) {
  const size_t plane = static_cast<size_t>(kSize) * kSize;
  Agreement g;
  int inter = 0, uni = 0;
  for (size_t i = 0; i < plane; ++i) {
    const bool ia = a[i] > 0.5f, ib = b[i] > 0.5f;
    inter += ia && ib;
    uni += ia || ib;
    if (!(ia && ib)) continue;
    ++g.both;
    g.max_angle = std::max({g.max_angle, std::abs(double(a[plane + i]) - b[plane + i]),
                            std::abs(double(a[2 * plane + i]) - b[2 * plane + i])});
    g.max_width = std::max(g.max_width, std::abs(double(a[3 * plane + i]) - b[3 * plane + i]));
  }
  g.iou = uni ? double(inter) / uni : 0;
  return g;
}

}  // namespace

TEST(MapTransform, MapsOfTransformedRectanglesEqualTransformedMaps) {
  const TargetOptions opt{TargetRegion::kCompact, TargetQuality::kBox, 150};
  const std::vector<float> maps = draw_targets(scene(), kSize, opt);
  const PlaneTransform cases[] = {
      {0.5, 1, 0, 0, false},      // rotation alone (29 degrees)
      {0, 1, 0, 0, true},         // flip alone
      {0, 1, 6, -9, false},       // shift alone
      {0, 0.8, 0, 0, false},      // scale alone
      {-1.2, 1, 3, 4, true},      // rotation, shift and flip
      {2.0, 0.9, -5, 2, true},    // all of them, past a quarter turn
  };
  for (const auto& t : cases) {
    SCOPED_TRACE(testing::Message() << "rotation " << t.rotation << " scale " << t.scale << " shift " << t.shift_r << ","
                                    << t.shift_c << " flip " << t.flip);
    std::vector<GraspRect> moved;
    for (const auto& r : scene()) moved.push_back(transform_rect(t, r, kSize));
    const Agreement g = compare(transform_grasp_maps(maps, kSize, t), draw_targets(moved, kSize, opt));
    // Rasterising moved rectangles (integer centres, pixel-centre tests) differs from moving
    // rasterised pixels by a pixel at the regions' edges: IoU 0.89-1 measured here.
    EXPECT_GT(g.iou, 0.8) << "where the grasps went";
    EXPECT_GT(g.both, 600) << "grasp pixels compared (799-1324 measured)";
    EXPECT_LT(g.max_angle, 1e-4) << "the angle law: 2θ' = 2θ + 2φ, a flip negates sin 2θ";
    EXPECT_LT(g.max_width, 1e-4);
  }
}

TEST(MapTransform, RectangleAnglesMoveByTheRotationAndMirrorWithTheFlip) {
  const GraspRect r = rect_at(40, 50, 0.3, 40, 20);
  const GraspRect turned = transform_rect({0.4, 1, 0, 0, false}, r, kSize);
  EXPECT_NEAR(turned.angle(), 0.7, 1e-9);
  EXPECT_NEAR(turned.length(), r.length(), 1e-9);
  const GraspRect mirrored = transform_rect({0, 1, 0, 0, true}, r, kSize);
  EXPECT_NEAR(mirrored.angle(), -0.3, 1e-9);
  EXPECT_NEAR(mirrored.center().c, kSize - 1 - 50, 1e-9);
  const GraspRect scaled = transform_rect({0, 0.5, 0, 0, false}, r, kSize);
  EXPECT_NEAR(scaled.length(), 20, 1e-9);
  // The centre of the plane stays put under rotation and scale.
  const PointRC mid{(kSize - 1) / 2.0, (kSize - 1) / 2.0};
  const PointRC m = transform_point({1.3, 0.7, 0, 0, false}, mid, kSize);
  EXPECT_NEAR(m.r, mid.r, 1e-9);
  EXPECT_NEAR(m.c, mid.c, 1e-9);
}

TEST(MapTransform, PixelsFromOutsideThePlaneAreBackgroundAndInvalid) {
  const std::vector<float> maps = draw_targets(scene(), kSize, {});
  std::vector<float> valid;
  const auto out = transform_grasp_maps(maps, kSize, {0, 1, 0, 30, false}, &valid);  // 30 px to the right
  const size_t plane = static_cast<size_t>(kSize) * kSize;
  for (int r = 0; r < kSize; ++r) {
    EXPECT_EQ(valid[static_cast<size_t>(r) * kSize + 10], 0.0f) << r;  // came from column -20
    EXPECT_EQ(out[static_cast<size_t>(r) * kSize + 10], 0.0f);
    EXPECT_EQ(out[plane + static_cast<size_t>(r) * kSize + 10], 1.0f) << "background cos 2θ";
    EXPECT_EQ(valid[static_cast<size_t>(r) * kSize + 50], 1.0f) << r;
  }
  EXPECT_THROW(transform_grasp_maps(std::vector<float>(10), kSize, {}), Error);
  EXPECT_THROW(transform_grasp_maps(maps, kSize, {0, 0, 0, 0, false}), Error);
}

// The input planes move with the same geometry: a blob at p in every channel lands at
// transform_point(p) (its centre of mass, bilinear sampling), sources outside read 0.
TEST(MapTransform, InputPlanesMoveWhereTransformPointSays) {
  const int channels = 2;
  std::vector<float> planes(static_cast<size_t>(channels) * kSize * kSize, 0.0f);
  const PointRC p{40, 90};
  for (int k = 0; k < channels; ++k)
    for (int dr = -2; dr <= 2; ++dr)
      for (int dc = -2; dc <= 2; ++dc)
        planes[static_cast<size_t>(k) * kSize * kSize + static_cast<size_t>(p.r + dr) * kSize + (p.c + dc)] = k + 1.0f;
  for (const PlaneTransform& t : {PlaneTransform{0.6, 1.0, 0, 0, false}, PlaneTransform{-0.3, 1.1, 5, -7, true},
                                  PlaneTransform{M_PI / 2, 0.9, -3, 4, false}}) {
    const std::vector<float> out = transform_planes(planes, channels, kSize, t);
    const PointRC want = transform_point(t, p, kSize);
    for (int k = 0; k < channels; ++k) {
      double sum = 0, sr = 0, sc = 0;
      for (int r = 0; r < kSize; ++r)
        for (int c = 0; c < kSize; ++c) {
          const double v = out[static_cast<size_t>(k) * kSize * kSize + static_cast<size_t>(r) * kSize + c];
          sum += v, sr += v * r, sc += v * c;
        }
      ASSERT_GT(sum, 0);
      EXPECT_NEAR(sr / sum, want.r, 0.3) << "rotation " << t.rotation << " channel " << k;
      EXPECT_NEAR(sc / sum, want.c, 0.3) << "rotation " << t.rotation << " channel " << k;
      EXPECT_NEAR(sum / (25.0 * (k + 1)), t.scale * t.scale, 0.08);  // the blob's area scales with scale^2
    }
  }
  // A shift past the edge: what comes in from outside is 0.
  const std::vector<float> ones(static_cast<size_t>(kSize) * kSize, 1.0f);
  const std::vector<float> shifted = transform_planes(ones, 1, kSize, {0, 1.0, 0, 10, false});
  EXPECT_EQ(shifted[5], 0.0f);           // row 0, column 5: its source is column -5
  EXPECT_EQ(shifted[kSize / 2], 1.0f);   // inside
  EXPECT_THROW(transform_planes(ones, 2, kSize, {}), Error);
}
