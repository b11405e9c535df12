// Tests of the rectangle metric: golden IoU cases, rasterisation rules, floor-mod angle gate.
#include "eval/rect_metric.h"

#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "common/check.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::eval;

namespace {

GraspRect rect_from_json(const nlohmann::json& pts) {
  GraspRect r;
  for (int i = 0; i < 4; ++i) r.pts[size_t(i)] = {pts.at(i).at(0).get<double>(), pts.at(i).at(1).get<double>()};
  return r;
}

// Axis-aligned rectangle with corners in the reference order: p0->p1 along the columns.
GraspRect box(double r0, double c0, double r1, double c1) {
  GraspRect g;
  g.pts = {PointRC{r0, c0}, PointRC{r0, c1}, PointRC{r1, c1}, PointRC{r1, c0}};
  return g;
}

}  // namespace

TEST(RectMetric, AllGoldenIouCasesMatchTheReference) {
  GRASP_SHARED_FILE(path, "golden/rect_iou_cases.json");
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto& cases = j.at("cases");
  ASSERT_EQ(cases.size(), 300u);
  int nonzero = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    const double expected = cases[i].at("iou").get<double>();
    const double got = rect_iou(rect_from_json(cases[i].at("pred_points_rc")), rect_from_json(cases[i].at("gt_points_rc")));
    EXPECT_NEAR(got, expected, 1e-6) << "case " << i;
    nonzero += expected > 0;
  }
  EXPECT_GT(nonzero, 50);  // the fixture exercises the rasterisation, not only the gate
}

TEST(RectMetric, IntegerBoxIncludesItsEdgesAndVertices) {
  const auto px = polygon_pixels(box(2, 3, 4, 7));  // rows 2..4, cols 3..7 inclusive
  EXPECT_EQ(px.size(), 15u);
  EXPECT_EQ(px.front(), (PixelRC{2, 3}));
  EXPECT_EQ(px.back(), (PixelRC{4, 7}));
}

TEST(RectMetric, FractionalBoxScansFromTruncatedMinToCeiledMax) {
  const auto px = polygon_pixels(box(1.5, 1.5, 3.5, 2.5));  // integer points inside: rows 2..3, col 2
  ASSERT_EQ(px.size(), 2u);
  EXPECT_EQ(px[0], (PixelRC{2, 2}));
  EXPECT_EQ(px[1], (PixelRC{3, 2}));
}

TEST(RectMetric, NegativeCoordinatesAreDropped) {
  const auto px = polygon_pixels(box(-3, -2, 1, 2));
  EXPECT_EQ(px.size(), 2u * 3u);  // rows 0..1, cols 0..2
  for (const PixelRC& p : px) EXPECT_TRUE(p.r >= 0 && p.c >= 0);
  EXPECT_TRUE(polygon_pixels(box(-9, -9, -2, -3)).empty());
  EXPECT_THROW(polygon_pixels(box(0, 0, 2e4, 2e4)), grasp::Error);
  // A GT box hanging over the left border keeps only its visible part in the IoU.
  EXPECT_DOUBLE_EQ(rect_iou(box(0, 0, 4, 4), box(0, -5, 4, 4)), 1.0);
}

TEST(RectMetric, IouOfKnownOverlaps) {
  EXPECT_DOUBLE_EQ(rect_iou(box(0, 0, 9, 9), box(0, 0, 9, 9)), 1.0);
  // 10x10 vs 10x10 shifted by 5 columns: 50 common of 150.
  EXPECT_DOUBLE_EQ(rect_iou(box(0, 0, 9, 9), box(0, 5, 9, 14)), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(rect_iou(box(0, 0, 9, 9), box(20, 20, 29, 29)), 0.0);
}

TEST(RectMetric, AngleGateUsesFloorModulo) {
  // Axes at +80° and -80° are 20° apart modulo π; fmod would give 160° and reject.
  const double a = 80 * M_PI / 180, b = -80 * M_PI / 180;
  EXPECT_NEAR(axis_angle_difference(a, b), 20 * M_PI / 180, 1e-12);
  EXPECT_NEAR(axis_angle_difference(b, a), 20 * M_PI / 180, 1e-12);
  EXPECT_NEAR(axis_angle_difference(0.1, 0.1 + M_PI), 0.0, 1e-12);
  EXPECT_NEAR(axis_angle_difference(0.0, 50 * M_PI / 180), 50 * M_PI / 180, 1e-12);

  Grasp g1{{50, 50}, a, 40, 20, 1}, g2{{50, 50}, b, 40, 20, 1};
  EXPECT_GT(rect_iou(g1.to_rect(), g2.to_rect()), 0.0);
  Grasp g3{{50, 50}, a - 31 * M_PI / 180 + M_PI, 40, 20, 1};  // 31° from g1, wrapped by π
  EXPECT_EQ(rect_iou(g1.to_rect(), g3.to_rect()), 0.0);
  EXPECT_GT(rect_iou(g1.to_rect(), g3.to_rect(), 32 * M_PI / 180), 0.0);
}

TEST(RectMetric, MatchIsStrictAndAnyOfTopKIsEnough) {
  const std::vector<GraspRect> gts = {box(0, 0, 9, 9)};
  // A grasp whose rectangle is exactly the 10x10 box shifted by 5 columns: IoU = 1/3.
  Grasp shifted{{4.5, 9.5}, 0.0, 9, 9, 0.9};
  Grasp far{{60, 60}, 0.0, 9, 9, 0.95};
  MetricOptions at_third;
  at_third.iou_threshold = 50.0 / 150.0;
  EXPECT_FALSE(match_grasps({shifted}, gts, at_third).success);  // equal is not greater
  MetricOptions lower;
  lower.iou_threshold = 0.3;
  const MatchResult one = match_grasps({far}, gts, lower);
  EXPECT_FALSE(one.success);
  EXPECT_EQ(one.best_index, 0);
  const MatchResult two = match_grasps({far, shifted}, gts, lower);
  EXPECT_TRUE(two.success);
  EXPECT_EQ(two.best_index, 1);
  EXPECT_NEAR(two.max_iou, 50.0 / 150.0, 1e-12);
  EXPECT_FALSE(match_grasps({}, gts).success);
  EXPECT_EQ(match_grasps({}, gts).best_index, -1);
}
