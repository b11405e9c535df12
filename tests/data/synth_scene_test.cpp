// Tests of the synthetic Cornell-layout generator: determinism, file formats, grasp geometry.
#include "data/synth_scene.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "data/cornell.h"
#include "data/synth_random.h"
#include "data/synth_writer.h"
#include "support/scratch.h"

namespace fs = std::filesystem;
using namespace grasp;
using namespace grasp::data;

namespace {

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Parses a Cornell rectangle file back: 4 lines "x y" per rectangle.
std::vector<GraspRect> parse_rects(const fs::path& file) {
  std::ifstream in(file);
  std::vector<GraspRect> rects;
  std::string line;
  int n = 0;
  GraspRect rect;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    double x = 0, y = 0;
    std::string rest;
    EXPECT_TRUE(static_cast<bool>(ls >> x >> y)) << file << ": bad line \"" << line << "\"";
    EXPECT_FALSE(static_cast<bool>(ls >> rest)) << file << ": extra tokens in \"" << line << "\"";
    rect.pts[n % 4] = {y, x};
    if (++n % 4 == 0) rects.push_back(rect);
  }
  EXPECT_EQ(n % 4, 0) << file;
  return rects;
}

bool inside(const GraspRect& r, int w, int h) {
  for (const auto& p : r.pts)
    if (!(p.c >= 0 && p.c <= w - 1 && p.r >= 0 && p.r <= h - 1)) return false;
  return true;
}

float at(const cv::Mat& depth, const PointRC& p) {
  return depth.at<float>(static_cast<int>(std::lround(p.r)), static_cast<int>(std::lround(p.c)));
}

}  // namespace

TEST(Synth, SameSeedSameSampleOtherSeedOtherSample) {
  const SynthSample a = generate_synth_sample(11, 3), b = generate_synth_sample(11, 3), c = generate_synth_sample(12, 3);
  EXPECT_EQ(cv::norm(a.render.bgr, b.render.bgr, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.render.depth, b.render.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(format_cornell_rects(a.positive), format_cornell_rects(b.positive));
  EXPECT_EQ(format_cornell_rects(a.negative), format_cornell_rects(b.negative));
  EXPECT_GT(cv::norm(a.render.bgr, c.render.bgr, cv::NORM_INF), 0.0);
  EXPECT_NE(format_cornell_rects(a.positive), format_cornell_rects(c.positive));
}

TEST(Synth, PositiveGraspsSitOnObjectsWithJawsBesideThem) {
  int positives = 0, negatives = 0, boxes_with_two_angles = 0;
  for (int k = 0; k < 12; ++k) {
    const SynthSample s = generate_synth_sample(21, k);
    ASSERT_FALSE(s.scene.objects.empty());
    EXPECT_FALSE(s.positive.empty()) << "image " << k;
    EXPECT_FALSE(s.negative.empty()) << "image " << k;
    positives += static_cast<int>(s.positive.size());
    negatives += static_cast<int>(s.negative.size());
    const double max_opening_px = s.scene.camera.fx * 0.09 / (s.scene.camera.height_above_table - 0.13);
    for (const auto& r : s.positive) {
      ASSERT_TRUE(inside(r, 640, 480));
      const PointRC c = r.center();
      EXPECT_GE(s.render.object_id.at<int>(static_cast<int>(std::lround(c.r)), static_cast<int>(std::lround(c.c))), 0)
          << "image " << k << ": a positive grasp centred on the table";
      EXPECT_GT(r.length(), 5.0);
      EXPECT_LT(r.length(), max_opening_px);
      EXPECT_GT(r.width(), 5.0);
      // Jaws (middles of edges p1->p2 and p3->p0) look down on something farther than the grasped
      // top: the nearest point on the segment between them (a mug's centre is over its hollow).
      double top = 1e9;
      for (int i = 1; i < 20; ++i) {
        const double t = i / 20.0;
        const PointRC a{(r.pts[0].r + r.pts[3].r) / 2, (r.pts[0].c + r.pts[3].c) / 2};
        const PointRC b{(r.pts[1].r + r.pts[2].r) / 2, (r.pts[1].c + r.pts[2].c) / 2};
        top = std::min(top, double(at(s.render.depth, {a.r + t * (b.r - a.r), a.c + t * (b.c - a.c)})));
      }
      const PointRC j1{(r.pts[1].r + r.pts[2].r) / 2, (r.pts[1].c + r.pts[2].c) / 2};
      const PointRC j2{(r.pts[3].r + r.pts[0].r) / 2, (r.pts[3].c + r.pts[0].c) / 2};
      EXPECT_GT(at(s.render.depth, j1), top + 0.003) << "image " << k;
      EXPECT_GT(at(s.render.depth, j2), top + 0.003) << "image " << k;
    }
    // The same object gets grasps with different angles and widths.
    if (s.positive.size() >= 2) {
      double min_a = 9, max_a = -9, min_l = 1e9, max_l = 0;
      for (const auto& r : s.positive) {
        min_a = std::min(min_a, r.angle()), max_a = std::max(max_a, r.angle());
        min_l = std::min(min_l, r.length()), max_l = std::max(max_l, r.length());
      }
      boxes_with_two_angles += (max_a - min_a > 0.05 && max_l - min_l > 2.0);
    }
  }
  EXPECT_GE(positives, 40);
  EXPECT_GE(negatives, 12);
  EXPECT_GE(boxes_with_two_angles, 8);
}

TEST(Synth, CommandWritesTheCornellLayoutDeterministically) {
  const grasp::testing::Scratch scratch("synth_command");
  const fs::path& root = scratch.dir;
  const std::string cmd = std::string(GRASP_BINARY) + " synth --n 3 --seed 4 --out ";
  ASSERT_EQ(std::system((cmd + (root / "a").string() + " 2>/dev/null >/dev/null").c_str()), 0);
  ASSERT_EQ(std::system((cmd + (root / "b").string() + " --folder 07 2>/dev/null >/dev/null").c_str()), 0);
  for (int id = 100; id <= 102; ++id) {
    const std::string stem = "pcd0" + std::to_string(id);
    const fs::path dir = root / "a" / "01";
    for (const auto* suffix : {"r.png", "d.tiff", "cpos.txt", "cneg.txt"}) {
      ASSERT_TRUE(fs::exists(dir / (stem + suffix))) << stem << suffix;
      EXPECT_EQ(read_text(dir / (stem + suffix)), read_text(root / "b" / "07" / (stem + suffix))) << stem << suffix;
    }
    const cv::Mat rgb = cv::imread((dir / (stem + "r.png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(rgb.type(), CV_8UC3);
    ASSERT_EQ(rgb.size(), cv::Size(640, 480));
    const cv::Mat depth = cv::imread((dir / (stem + "d.tiff")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(depth.type(), CV_32FC1);
    ASSERT_EQ(depth.size(), cv::Size(640, 480));
    double lo = 0, hi = 0;
    cv::minMaxLoc(depth, &lo, &hi);
    EXPECT_GT(lo, 0.40) << stem;  // the nearest object top
    EXPECT_LT(hi, 0.95) << stem;  // the farthest table corner
    const float centre = depth.at<float>(240, 320), corner = depth.at<float>(5, 5);
    EXPECT_GT(std::max(centre, corner), 0.6f);
    const auto pos = parse_rects(dir / (stem + "cpos.txt"));
    const auto neg = parse_rects(dir / (stem + "cneg.txt"));
    EXPECT_GE(pos.size(), 1u);
    EXPECT_GE(neg.size(), 1u);
    for (const auto& r : pos) {
      EXPECT_TRUE(inside(r, 640, 480));
      // p0 -> p1 (opening) is perpendicular to p1 -> p2 (jaw).
      const double dot = (r.pts[1].r - r.pts[0].r) * (r.pts[2].r - r.pts[1].r) + (r.pts[1].c - r.pts[0].c) * (r.pts[2].c - r.pts[1].c);
      EXPECT_NEAR(dot / (r.length() * r.width()), 0.0, 0.01);
    }
    for (const auto& r : neg) EXPECT_TRUE(inside(r, 640, 480));
  }
  // The project's Cornell loader reads the synthetic tree like the real one.
  const CornellDataset dataset(root / "a");
  ASSERT_EQ(dataset.size(), 3u);
  EXPECT_EQ(dataset.total_rects(), parse_rects(root / "a" / "01" / "pcd0100cpos.txt").size() +
                                       parse_rects(root / "a" / "01" / "pcd0101cpos.txt").size() +
                                       parse_rects(root / "a" / "01" / "pcd0102cpos.txt").size());
}

// Image 971 of seed 1 (pcd1071 of `grasp synth --n 1000 --seed 1`) first draws a scene without a
// positive grasp, which used to be written as an empty cpos file that the Cornell reader refuses.
TEST(Synth, AnImageWhoseFirstSceneHasNoGraspTakesTheNextSceneOfItsStream) {
  const SynthSample s = generate_synth_sample(1, 971);
  EXPECT_FALSE(s.positive.empty());
  EXPECT_FALSE(s.scene.objects.empty());
  // The first scene of the stream has none (what the regeneration is for).
  uint64_t stream = derive_seed(1, 971);
  SynthSample first;
  first.scene = sample_scene(splitmix64(stream));
  first.render = render_scene(first.scene, splitmix64(stream));
  make_synth_grasps(first, splitmix64(stream));
  EXPECT_TRUE(first.positive.empty());
  // Other images are what they were: their first scene.
  const SynthSample a = generate_synth_sample(1, 970);
  stream = derive_seed(1, 970);
  const SynthScene scene = sample_scene(splitmix64(stream));
  const uint64_t noise = splitmix64(stream);
  EXPECT_EQ(cv::norm(a.render.bgr, render_scene(scene, noise).bgr, cv::NORM_INF), 0.0);
}
