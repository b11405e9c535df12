// Target maps and polygon rasterisation: skimage semantics, compact vs shipped-bug regions, order.
#include "data/targets.h"

#include <gtest/gtest.h>

#include <cmath>

#include "data/polygon.h"

using namespace grasp;
using namespace grasp::data;

namespace {

GraspRect axis_rect(double r0, double c0, double r1, double c1) {
  // p0 -> p1 along columns (the grasp axis), p1 -> p2 along rows (the jaw).
  GraspRect g;
  g.pts = {PointRC{r0, c0}, PointRC{r0, c1}, PointRC{r1, c1}, PointRC{r1, c0}};
  return g;
}

Grasp grasp_at(double row, double col, double angle, double length, double width) {
  Grasp g;
  g.center = {row, col};
  g.angle = angle;
  g.length = length;
  g.width = width;
  return g;
}

size_t count_pos(const std::vector<float>& t, int size) {
  size_t n = 0;
  for (int i = 0; i < size * size; ++i) n += t[i] > 0.5f;
  return n;
}

}  // namespace

TEST(Polygon, IntegerBoundaryPixelsAreInsideAndNegativesDropped) {
  // A 3 x 4 integer rectangle covers 4 x 5 pixels: the boundary counts, as in skimage >= 0.16.
  EXPECT_EQ(rect_pixels(axis_rect(2, 3, 5, 7), 0, 0).size(), 20u);
  EXPECT_EQ(classify_point({{0, 0}, {0, 4}, {4, 4}, {4, 0}}, 0, 0), PointInPolygon::kVertex);
  EXPECT_EQ(classify_point({{0, 0}, {0, 4}, {4, 4}, {4, 0}}, 0, 2), PointInPolygon::kEdge);
  EXPECT_EQ(classify_point({{0, 0}, {0, 4}, {4, 4}, {4, 0}}, 2, 2), PointInPolygon::kInside);
  EXPECT_EQ(classify_point({{0, 0}, {0, 4}, {4, 4}, {4, 0}}, 5, 2), PointInPolygon::kOutside);
  // Negative coordinates are dropped; the shape clips the far side.
  EXPECT_EQ(rect_pixels(axis_rect(-3, -3, 1, 1), 0, 0).size(), 4u);
  EXPECT_EQ(rect_pixels(axis_rect(8, 8, 12, 12), 10, 10).size(), 4u);
  // A rotated square: 45 degrees, half-diagonal 2 around (5, 5) -> the 13 lattice points |dr|+|dc| <= 2.
  EXPECT_EQ(polygon_pixels({{3, 5}, {5, 7}, {7, 5}, {5, 3}}, 0, 0).size(), 13u);
}

TEST(Targets, CompactRegionIsLengthOverThreeByFullWidth) {
  // Length 60 along the columns, jaw width 20 along the rows, centre (50, 60).
  const GraspRect r = axis_rect(40, 30, 60, 90);
  const GraspRect compact = target_region(r, TargetRegion::kCompact);
  EXPECT_NEAR(compact.length(), 20, 1e-9);
  EXPECT_NEAR(compact.width(), 20, 1e-9);
  EXPECT_NEAR(compact.center().r, 50, 1e-9);
  EXPECT_NEAR(compact.center().c, 60, 1e-9);
  const GraspRect bug = target_region(r, TargetRegion::kReferenceBug);
  EXPECT_NEAR(bug.length(), 20, 1e-9);  // the jaw width, along the grasp axis
  EXPECT_NEAR(bug.width(), 30, 1e-9);   // the default 30 px across
  const auto t = draw_targets({r}, 224);
  EXPECT_EQ(count_pos(t, 224), 21u * 21u);
  TargetOptions parity;
  parity.region = TargetRegion::kReferenceBug;
  EXPECT_EQ(count_pos(draw_targets({r}, 224, parity), 224), 21u * 31u);
}

TEST(Targets, MapsHoldAngleAndClippedWidthAndLaterRectanglesOverwrite) {
  const int size = 224;
  const size_t plane = size * size;
  const Grasp a = grasp_at(100, 100, 0.5, 150, 30);  // length wider than 112: clipped to 1
  Grasp b = a;
  b.angle = -0.3;
  b.length = 56;
  const auto t = draw_targets({a.to_rect(), b.to_rect()}, size);
  const size_t centre = 100 * size + 100;
  EXPECT_EQ(t[centre], 1.0f);
  EXPECT_NEAR(t[plane + centre], std::cos(2 * -0.3), 1e-6);  // b, drawn last, wins at the centre
  EXPECT_NEAR(t[2 * plane + centre], std::sin(2 * -0.3), 1e-6);
  EXPECT_NEAR(t[3 * plane + centre], 56.0 / 112, 1e-6);
  // Far along a's axis only a is drawn: width clipped at 112 px -> 1.
  const size_t on_a = static_cast<size_t>(100 - std::lround(20 * std::sin(0.5))) * size + (100 + std::lround(20 * std::cos(0.5)));
  EXPECT_EQ(t[on_a], 1.0f);
  EXPECT_NEAR(t[3 * plane + on_a], 1.0, 1e-6);
  EXPECT_NEAR(t[plane + on_a], std::cos(1.0), 1e-6);
  // Background: pos 0, cos 1, sin 0, width 0.
  EXPECT_EQ(t[0], 0.0f);
  EXPECT_EQ(t[plane], 1.0f);
  EXPECT_EQ(t[2 * plane], 0.0f);
  EXPECT_EQ(t[3 * plane], 0.0f);
}

TEST(Targets, GaussianQualityPeaksAtTheCentreOverTheSameRegion) {
  // Compact region 20 x 20 (length 60 / 3 along the columns, jaw 20 along the rows), centre (50, 60).
  const int size = 224;
  const size_t plane = size * size;
  const GraspRect r = axis_rect(40, 30, 60, 90);
  TargetOptions o;
  o.quality = TargetQuality::kGaussian;
  o.width_scale = 150;
  const auto t = draw_targets({r}, size, o);
  const auto box = draw_targets({r}, size);
  size_t nonzero = 0, box_nonzero = 0;
  for (size_t i = 0; i < plane; ++i) {
    nonzero += t[i] > 0;
    box_nonzero += box[i] > 0;
    ASSERT_LE(t[i], 1.f);
  }
  EXPECT_EQ(nonzero, box_nonzero);  // the same region: angle and width are painted where the box is
  const auto at = [&](int row, int col) { return t[static_cast<size_t>(row) * size + col]; };
  EXPECT_NEAR(at(50, 60), 1.0, 1e-6);
  // sigma = 20 / 4 = 5 px on both axes
  EXPECT_NEAR(at(50, 65), std::exp(-0.5), 1e-5);
  EXPECT_NEAR(at(55, 65), std::exp(-1.0), 1e-5);
  EXPECT_GT(at(50, 60), at(50, 55));
  EXPECT_NEAR(t[3 * plane + 50 * size + 60], 60.0 / 150, 1e-6);  // width over the given scale
  EXPECT_NEAR(t[plane + 50 * size + 60], 1.0, 1e-6);             // angle 0 -> cos 1
}

TEST(Targets, GaussianOverlapKeepsTheRectangleNearestItsCentre) {
  const int size = 224;
  const size_t plane = size * size;
  const Grasp a = grasp_at(100, 100, 0, 90, 30);
  Grasp b = a;
  b.center = {100, 110};
  b.angle = 0.4;
  TargetOptions o;
  o.quality = TargetQuality::kGaussian;
  // drawn a then b: a's centre keeps a's angle (with the box, b drawn last would overwrite it)
  const auto t = draw_targets({a.to_rect(), b.to_rect()}, size, o);
  EXPECT_NEAR(t[100 * size + 100], 1.0, 1e-6);
  EXPECT_NEAR(t[plane + 100 * size + 100], 1.0, 1e-6);
  EXPECT_NEAR(t[plane + 100 * size + 110], std::cos(0.8), 1e-6);
  const auto box = draw_targets({a.to_rect(), b.to_rect()}, size);
  EXPECT_NEAR(box[plane + 100 * size + 100], std::cos(0.8), 1e-6);
}
