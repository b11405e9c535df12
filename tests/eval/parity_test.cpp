// Parity with the reference pipeline: post-processing of real raw maps, detection and the metric.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "common/safetensors.h"
#include "eval/evaluator.h"
#include "eval/cornell_gt.h"
#include "support/compare.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::eval;
using grasp::eval::testing::cornell_gt_in_crop;
using grasp::testing::max_abs_diff;

namespace {

Map plane(const SafeTensorsFile& f, const std::string& key) {
  const StoredTensor& t = f.at(key);
  EXPECT_EQ(t.shape.size(), 2u) << key;
  return Map::from(t.to_f32(), int(t.shape[0]), int(t.shape[1]));
}

RawOutputs raw_outputs(const SafeTensorsFile& f, const std::string& id) {
  return {plane(f, id + ".pos"), plane(f, id + ".cos"), plane(f, id + ".sin"), plane(f, id + ".width")};
}

const nlohmann::json& reference_entry(const nlohmann::json& ref, const std::string& id) {
  for (const auto& e : ref.at("per_image"))
    if (e.at("id") == id) return e;
  throw std::runtime_error("no reference entry for " + id);
}

struct ModelCase {
  const char* forward;
  const char* reference;
};

const ModelCase kModels[] = {
    {"golden/ginnet_authors_forward.safetensors", "golden/reference_eval_ginnet_authors_epoch06.json"},
    {"golden/grconvnet3_ch16_forward.safetensors", "golden/reference_eval_grconvnet3_ch16_epoch30.json"},
};

}  // namespace

TEST(Parity, CropGroundTruthHelperMatchesTheReferenceCentre) {
  GRASP_SHARED_FILE(cpos, "data/cornell/01/pcd0100cpos.txt");
  const auto rects = cornell_gt_in_crop(cpos);
  ASSERT_FALSE(rects.empty());
  // The crop is centred on the GT centre, so the corners' mean lands near (112, 112).
  double sr = 0, sc = 0;
  for (const auto& r : rects)
    for (const auto& p : r.pts) sr += p.r, sc += p.c;
  EXPECT_NEAR(sr / (4.0 * rects.size()), 112.0, 1.0);
  EXPECT_NEAR(sc / (4.0 * rects.size()), 112.0, 1.0);
}

TEST(Parity, CropGroundTruthHelperSkipsNaNRectangles) {
  GRASP_SHARED_FILE(cpos, "data/cornell/01/pcd0132cpos.txt");  // 5 rectangles, 2 with NaN corners
  const auto rects = cornell_gt_in_crop(cpos);
  EXPECT_EQ(rects.size(), 3u);
  for (const auto& r : rects)
    for (const auto& p : r.pts) EXPECT_TRUE(std::isfinite(p.r) && std::isfinite(p.c));
}

TEST(Parity, PostProcessingMatchesFilteredReferenceMaps) {
  for (const ModelCase& m : kModels) {
    GRASP_SHARED_FILE(path, m.forward);
    const SafeTensorsFile f = read_safetensors(path);
    for (const std::string id : {"pcd0100", "pcd0101"}) {
      const RawOutputs raw = raw_outputs(f, id);
      const GraspMaps maps = post_process(raw.pos, raw.cos, raw.sin, raw.width);
      const Map q = plane(f, id + ".q_filtered"), angle = plane(f, id + ".angle_filtered"),
                width = plane(f, id + ".width_filtered");
      EXPECT_TRUE(maps.q.same_shape(q) && maps.angle.same_shape(angle) && maps.width.same_shape(width));
      EXPECT_LE(max_abs_diff(maps.q.data, q.data), 1e-4) << m.forward << " " << id;
      EXPECT_LE(max_abs_diff(maps.angle.data, angle.data), 1e-4) << m.forward << " " << id;
      EXPECT_LE(max_abs_diff(maps.width.data, width.data), 1e-4) << m.forward << " " << id;
    }
  }
}

TEST(Parity, SmoothingCosSinAvoidsTheWrapArtefact) {
  // A field of axes at ±(π/2 - ε): the reference blurs the raw angles to about 0 at the seam,
  // the cos/sin option keeps an axis near π/2 everywhere.
  Map pos(40, 40, 0.5f), c(40, 40), s(40, 40), w(40, 40, 0.3f);
  for (int r = 0; r < 40; ++r)
    for (int col = 0; col < 40; ++col) {
      const double angle = (col < 20 ? 1 : -1) * (M_PI / 2 - 0.05);
      c.at(r, col) = float(std::cos(2 * angle));
      s.at(r, col) = float(std::sin(2 * angle));
    }
  PostProcessOptions smooth;
  smooth.smooth_cos_sin = true;
  const GraspMaps ref = post_process(pos, c, s, w);
  const GraspMaps vec = post_process(pos, c, s, w, smooth);
  EXPECT_LT(std::abs(ref.angle.at(20, 20)), 0.5);  // the artefact
  EXPECT_GT(std::abs(vec.angle.at(20, 20)), M_PI / 2 - 0.1);
  EXPECT_NEAR(vec.width.at(5, 5), 0.3f * 150, 1e-4);
}

TEST(Parity, DetectionAndMetricMatchReferenceEvaluation) {
  for (const ModelCase& m : kModels) {
    GRASP_SHARED_FILE(path, m.forward);
    GRASP_SHARED_FILE(ref_path, m.reference);
    const SafeTensorsFile f = read_safetensors(path);
    std::ifstream in(ref_path);
    const nlohmann::json ref = nlohmann::json::parse(in);
    for (const std::string id : {"pcd0100", "pcd0101"}) {
      GRASP_SHARED_FILE(cpos, "data/cornell/01/" + id + "cpos.txt");
      SCOPED_TRACE(std::string(m.forward) + " " + id);
      const nlohmann::json& e = reference_entry(ref, id);
      const ImageResult r = evaluate_image(id, raw_outputs(f, id), cornell_gt_in_crop(cpos));
      ASSERT_TRUE(r.grasp.has_value());
      EXPECT_EQ(r.grasp->center.r, e.at("grasp").at("center_rc").at(0).get<double>());
      EXPECT_EQ(r.grasp->center.c, e.at("grasp").at("center_rc").at(1).get<double>());
      EXPECT_NEAR(r.grasp->angle, e.at("grasp").at("angle").get<double>(), 1e-4);
      EXPECT_NEAR(r.grasp->length, e.at("grasp").at("length").get<double>(), 1e-4);
      EXPECT_NEAR(r.grasp->width, e.at("grasp").at("width").get<double>(), 1e-4);
      EXPECT_EQ(r.success, e.at("success").get<bool>());
      EXPECT_NEAR(r.max_iou, e.at("max_iou").get<double>(), 1e-6);
    }
  }
}
