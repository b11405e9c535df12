// Tests of per-image evaluation, accumulation and the Markdown / JSON / CSV writers.
#include "eval/evaluator.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "support/scratch.h"

using namespace grasp;
using namespace grasp::eval;

namespace {

// Filtered maps with one grasp at (r, c): quality 0.9, angle 0, length 40.
GraspMaps one_grasp_maps(int r, int c) {
  GraspMaps m{Map(100, 100, 0.0f), Map(100, 100, 0.0f), Map(100, 100, 0.0f)};
  m.q.at(r, c) = 0.9f;
  m.width.at(r, c) = 40.0f;
  return m;
}

GraspRect box(double r0, double c0, double r1, double c1) {
  GraspRect g;
  g.pts = {PointRC{r0, c0}, PointRC{r0, c1}, PointRC{r1, c1}, PointRC{r1, c0}};
  return g;
}

ImageResult result(const std::string& id, bool success, double iou, double fwd, double total, bool has_grasp = true) {
  ImageResult r;
  r.id = id;
  r.success = success;
  r.max_iou = iou;
  if (has_grasp) r.grasp = Grasp{{50, 60}, 0.25, 40, 20, 0.8};
  r.forward_ms = fwd;
  r.total_ms = total;
  return r;
}

EvalResult sample_result(const std::string& checkpoint) {
  EvalResult e;
  e.checkpoint = checkpoint;
  e.dataset = "cornell";
  e.split = "all";
  e.add(result("pcd0100", true, 0.42, 10, 20));
  e.add(result("pcd0101", false, 0.10, 20, 30));
  e.add(result("pcd0102", false, 0.0, 30, 40, false));
  e.add(result("pcd0103", true, 0.31, 40, 50));
  return e;
}

}  // namespace

TEST(Evaluator, GraspOnTheGroundTruthSucceedsAndOffItFails) {
  const std::vector<GraspRect> gts = {box(40, 30, 60, 70)};  // 40 long along the columns, 20 high
  const ImageResult hit = evaluate_maps("a", one_grasp_maps(50, 50), gts);
  ASSERT_TRUE(hit.grasp.has_value());
  EXPECT_TRUE(hit.success);
  EXPECT_GT(hit.max_iou, 0.9);
  EXPECT_EQ(hit.grasps.size(), 1u);
  const ImageResult miss = evaluate_maps("b", one_grasp_maps(50, 75), gts);
  EXPECT_FALSE(miss.success);
  EXPECT_LT(miss.max_iou, 0.25);
  GraspMaps flat = one_grasp_maps(50, 50);
  flat.q.at(50, 50) = 0.1f;  // below the threshold: no grasp
  const ImageResult none = evaluate_maps("c", flat, gts);
  EXPECT_FALSE(none.success);
  EXPECT_FALSE(none.grasp.has_value());
  EXPECT_EQ(none.max_iou, 0.0);
}

TEST(Evaluator, TopKReportsTheGraspThatMatched) {
  GraspMaps m = one_grasp_maps(50, 50);
  m.q.at(25, 25) = 0.95f;  // a stronger peak away from the GT
  m.width.at(25, 25) = 40.0f;
  const std::vector<GraspRect> gts = {box(40, 30, 60, 70)};
  EXPECT_FALSE(evaluate_maps("top1", m, gts).success);
  EvalOptions top2;
  top2.detect.peaks.num_peaks = 2;
  const ImageResult r = evaluate_maps("top2", m, gts, top2);
  EXPECT_TRUE(r.success);
  ASSERT_EQ(r.grasps.size(), 2u);
  EXPECT_EQ(r.grasps[0].center.r, 25);
  EXPECT_EQ(r.grasp->center.r, 50);
}

TEST(Evaluator, EvaluateImageRunsPostProcessingAndReturnsTheMaps) {
  RawOutputs raw{Map(100, 100, 0.0f), Map(100, 100, 1.0f), Map(100, 100, 0.0f), Map(100, 100, 0.0f)};
  for (int r = 45; r <= 55; ++r)
    for (int c = 45; c <= 55; ++c) raw.pos.at(r, c) = 1.0f, raw.width.at(r, c) = 40.0f / 150.0f;
  GraspMaps maps;
  const ImageResult r = evaluate_image("x", raw, {box(40, 30, 60, 70)}, {}, &maps);
  ASSERT_TRUE(r.grasp.has_value());
  EXPECT_EQ(r.grasp->center.r, 50);
  EXPECT_EQ(r.grasp->center.c, 50);
  EXPECT_NEAR(r.grasp->length, 40.0, 1e-3);
  EXPECT_TRUE(r.success);
  EXPECT_EQ(maps.q.rows, 100);
  EXPECT_THROW(evaluate_image("bad", {Map(4, 4), Map(4, 4), Map(4, 4), Map(5, 4)}, {}), Error);
}

TEST(Evaluator, AccumulatesCountsAccuracyAndTimings) {
  const EvalResult e = sample_result("w");
  EXPECT_EQ(e.images(), 4);
  EXPECT_EQ(e.correct(), 2);
  EXPECT_DOUBLE_EQ(e.accuracy(), 0.5);
  EXPECT_DOUBLE_EQ(e.mean_forward_ms(), 25.0);
  EXPECT_DOUBLE_EQ(e.mean_total_ms(), 35.0);
  EXPECT_EQ(e.correct_at(0.25), 2);
  EXPECT_EQ(e.correct_at(0.35), 1);
  EXPECT_EQ(e.correct_at(0.42), 0);  // strict
  EXPECT_EQ(EvalResult{}.accuracy(), 0.0);
}

TEST(Evaluator, MarkdownTableHasOneRowPerCheckpointAndOptionalSweep) {
  const std::string t = markdown_table({sample_result("ginnet"), sample_result("grconv")});
  std::istringstream is(t);
  std::vector<std::string> lines;
  for (std::string l; std::getline(is, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], "| checkpoint | dataset | split | images | correct | accuracy | mean forward ms | mean total ms |");
  EXPECT_EQ(lines[2], "| ginnet | cornell | all | 4 | 2 | 50.00 % | 25.00 | 35.00 |");
  EXPECT_NE(lines[3].find("| grconv |"), std::string::npos);
  const std::string s = markdown_table({sample_result("g")}, default_iou_sweep());
  EXPECT_NE(s.find("acc@0.25 | acc@0.30 | acc@0.35 | acc@0.40 |"), std::string::npos);
  EXPECT_NE(s.find("| 50.00 % | 50.00 % | 25.00 % | 25.00 % |"), std::string::npos) << s;
}

TEST(Evaluator, JsonHasTheDocumentedStructure) {
  const nlohmann::json j = to_json(sample_result("w"));
  EXPECT_EQ(j.at("images"), 4);
  EXPECT_EQ(j.at("correct"), 2);
  EXPECT_DOUBLE_EQ(j.at("accuracy").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j.at("timing").at("mean_forward_ms").get<double>(), 25.0);
  EXPECT_DOUBLE_EQ(j.at("timing").at("mean_total_ms").get<double>(), 35.0);
  const auto& p = j.at("per_image");
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].at("id"), "pcd0100");
  EXPECT_EQ(p[0].at("success"), true);
  EXPECT_DOUBLE_EQ(p[0].at("max_iou").get<double>(), 0.42);
  EXPECT_TRUE(p[0].at("grasp").at("center_rc").at(0).is_number_integer());
  EXPECT_EQ(p[0].at("grasp").at("center_rc"), nlohmann::json::array({50, 60}));
  EXPECT_DOUBLE_EQ(p[0].at("grasp").at("angle").get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(p[0].at("grasp").at("length").get<double>(), 40);
  EXPECT_DOUBLE_EQ(p[0].at("grasp").at("width").get<double>(), 20);
  EXPECT_TRUE(p[2].at("grasp").is_null());
}

TEST(Evaluator, JsonAndCsvFilesRoundTrip) {
  const grasp::testing::Scratch scratch("eval_writers");
  const auto& dir = scratch.dir;
  write_json(dir / "one.json", {sample_result("a")});
  std::ifstream one(dir / "one.json");
  EXPECT_EQ(nlohmann::json::parse(one).at("checkpoint"), "a");
  write_json(dir / "two.json", {sample_result("a"), sample_result("b")});
  std::ifstream two(dir / "two.json");
  const auto j2 = nlohmann::json::parse(two);
  ASSERT_TRUE(j2.is_array());
  EXPECT_EQ(j2.at(1).at("checkpoint"), "b");
  EXPECT_THROW(write_json(dir / "none.json", {}), Error);

  write_csv(dir / "r.csv", {sample_result("a,b")});
  std::ifstream csv(dir / "r.csv");
  std::vector<std::string> lines;
  for (std::string l; std::getline(csv, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0], "checkpoint,id,success,max_iou,center_r,center_c,angle,length,width,quality,forward_ms,total_ms");
  EXPECT_EQ(lines[1].rfind("\"a,b\",pcd0100,1,0.41999999999999998,50,60,0.25,40,20,", 0), 0u) << lines[1];
  EXPECT_EQ(lines[3], "\"a,b\",pcd0102,0,0,,,,,,,30,40");
}
