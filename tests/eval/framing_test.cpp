// predict_framed: the framing modes agree where they must (a frame the size of one crop), tiles are
// stitched from the tile each pixel is most central in, the whole frame is padded to the stride, a
// scale maps grasps back, the framing text is parsed with clear errors, and on real off-centre frames
// the default framing finds the grasp where the centre crop does not.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <cstdio>
#include <random>

#include "common/check.h"
#include "data/cornell.h"
#include "eval/framing.h"
#include "eval/rect_metric.h"
#include "nn/checkpoint.h"
#include "nn/models/factory.h"
#include "support/error_of.h"
#include "support/shared.h"

using namespace grasp;
using grasp::testing::error_of;

namespace {

std::shared_ptr<nn::GraspModel> tiny_model() {
  nn::ModelConfig c;
  c.arch = "grconvnet";
  c.channel_size = 4;
  c.input_channels = 4;
  return nn::make_model(c);
}

// A smooth random RGB-D frame [rows, cols] (depth around 1 m).
void random_frame(int rows, int cols, cv::Mat& rgb, cv::Mat& depth, unsigned seed = 7) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  cv::Mat small_rgb(rows / 8 + 1, cols / 8 + 1, CV_8UC3), small_depth(rows / 8 + 1, cols / 8 + 1, CV_32FC1);
  for (int r = 0; r < small_rgb.rows; ++r)
    for (int c = 0; c < small_rgb.cols; ++c) {
      small_rgb.at<cv::Vec3b>(r, c) = cv::Vec3b(uchar(255 * u(gen)), uchar(255 * u(gen)), uchar(255 * u(gen)));
      small_depth.at<float>(r, c) = 0.9f + 0.2f * u(gen);
    }
  cv::resize(small_rgb, rgb, cv::Size(cols, rows), 0, 0, cv::INTER_LINEAR);
  cv::resize(small_depth, depth, cv::Size(cols, rows), 0, 0, cv::INTER_LINEAR);
}

eval::EvalOptions every_peak() {
  eval::EvalOptions o;
  o.detect.peaks.threshold_abs = -1e9;  // random weights: every local maximum is a grasp
  o.detect.peaks.num_peaks = 5;
  return o;
}

void expect_same_maps(const eval::GraspMaps& a, const eval::GraspMaps& b) {
  ASSERT_TRUE(a.q.same_shape(b.q));
  EXPECT_EQ(a.q.data, b.q.data);
  EXPECT_EQ(a.angle.data, b.angle.data);
  EXPECT_EQ(a.width.data, b.width.data);
}

}  // namespace

TEST(Framing, ParsesEveryModeAndNamesTheChoicesOnATypo) {
  EXPECT_EQ(eval::parse_framing("tiles", 224).mode, eval::FramingMode::kTiles);
  EXPECT_EQ(eval::parse_framing("whole", 224).mode, eval::FramingMode::kWhole);
  const eval::Framing centre = eval::parse_framing("center", 224);
  EXPECT_EQ(centre.mode, eval::FramingMode::kCrop);
  EXPECT_TRUE(centre.at_center);
  const eval::Framing at = eval::parse_framing("300.5,120", 160);
  EXPECT_EQ(at.mode, eval::FramingMode::kCrop);
  EXPECT_FALSE(at.at_center);
  EXPECT_EQ(at.x, 300.5);
  EXPECT_EQ(at.y, 120);
  EXPECT_EQ(at.crop_size, 160);
  EXPECT_EQ(eval::to_string(eval::parse_framing("tiles", 224)), "tiles, 224 px");
  EXPECT_EQ(eval::to_string(eval::parse_framing("center", 0)), "center, largest square");

  EXPECT_EQ(error_of([] { eval::parse_framing("tile", 224, "--frame"); }),
            "--frame: expected 'tiles', 'whole', 'center' or 'x,y' (column,row), got 'tile' (did you mean 'tiles'?)");
  EXPECT_NE(error_of([] { eval::parse_framing("1,two", 224); }).find("two numbers"), std::string::npos);
  EXPECT_NE(error_of([] { eval::parse_framing("-1,5", 224); }).find("x, y >= 0"), std::string::npos);
  EXPECT_NE(error_of([] { eval::parse_framing("tiles", 0); }).find("--crop-size: expected a positive side"),
            std::string::npos);
}

// On a frame exactly one crop in size every mode reads the same window: the same maps and grasps.
TEST(Framing, OnAFrameOfOneCropEveryModeAgrees) {
  auto model = tiny_model();
  cv::Mat rgb, depth;
  random_frame(224, 224, rgb, depth);
  const eval::EvalOptions o = every_peak();
  const eval::PredictResult crop = eval::predict_framed(*model, rgb, depth, eval::parse_framing("center", 224), o);
  ASSERT_FALSE(crop.grasps.empty());
  for (const std::string mode : {"tiles", "whole"}) {
    std::string note;
    const eval::PredictResult p = eval::predict_framed(*model, rgb, depth, eval::parse_framing(mode, 224), o, &note);
    SCOPED_TRACE(mode + ": " + note);
    expect_same_maps(p.maps, crop.maps);
    ASSERT_EQ(p.grasps.size(), crop.grasps.size());
    for (size_t k = 0; k < p.grasps.size(); ++k) {
      EXPECT_EQ(p.grasps[k].center.r, crop.grasps[k].center.r);
      EXPECT_EQ(p.grasps[k].center.c, crop.grasps[k].center.c);
      EXPECT_EQ(p.grasps[k].quality, crop.grasps[k].quality);
    }
  }
}

// Tiles every half tile (origins 0, 112, 224 on 448 px): a pixel's maps are those of the tile whose
// centre is nearest, away from the seams where the blur mixes two tiles. A wrong owner differs by
// far more than the tolerance (another window's normalisation and context).
TEST(Framing, TilesAreStitchedFromTheTileEachPixelIsMostCentralIn) {
  auto model = tiny_model();
  cv::Mat rgb, depth;
  random_frame(448, 448, rgb, depth, 11);
  const eval::EvalOptions o = every_peak();
  const eval::PredictResult tiles = eval::predict_framed(*model, rgb, depth, eval::parse_framing("tiles", 224), o);
  ASSERT_EQ(tiles.maps.q.rows, 448);
  ASSERT_EQ(tiles.maps.q.cols, 448);
  // (row, col) in the frame → the origin of the tile that owns it: [0, 168) → 0, [168, 280) → 112, [280, 448) → 224.
  for (const auto& [r, c, tr, tc] : {std::array{50, 50, 0, 0}, {200, 250, 112, 112}, {400, 60, 224, 0}, {230, 420, 112, 224}}) {
    SCOPED_TRACE(::testing::Message() << "pixel (" << r << ", " << c << ")");
    eval::Framing at = eval::parse_framing(std::to_string(tc + 112) + "," + std::to_string(tr + 112), 224);
    const eval::PredictResult crop = eval::predict_framed(*model, rgb, depth, at, o);
    ASSERT_EQ(crop.crop.top, tr);
    ASSERT_EQ(crop.crop.left, tc);
    // The tiles run as one batch: equal up to the kernels' float rounding for another batch size.
    EXPECT_NEAR(tiles.maps.q.at(r, c), crop.maps.q.at(r - tr, c - tc), 1e-5);
    EXPECT_NEAR(tiles.maps.angle.at(r, c), crop.maps.angle.at(r - tr, c - tc), 1e-4);
    EXPECT_NEAR(tiles.maps.width.at(r, c), crop.maps.width.at(r - tr, c - tc), 1e-3);
  }
  EXPECT_EQ(tiles.crop.top, 0);
  EXPECT_EQ(tiles.crop.left, 0);
  EXPECT_TRUE(tiles.crop.input.empty());  // no single window was read
}

// A 250 x 230 frame is read padded to 256 x 256; no grasp lies in the padding.
TEST(Framing, TheWholeFrameIsPaddedToTheStrideAndNoGraspLiesInThePadding) {
  auto model = tiny_model();
  cv::Mat rgb, depth;
  random_frame(230, 250, rgb, depth, 3);
  eval::EvalOptions o = every_peak();
  o.detect.peaks.num_peaks = 0;  // all of them
  o.detect.peaks.min_distance = 3;
  std::string note;
  const eval::PredictResult p = eval::predict_framed(*model, rgb, depth, eval::parse_framing("whole", 224), o, &note);
  EXPECT_EQ(note, "whole frame (256 x 256 read)");
  EXPECT_EQ(p.crop.rows, 256);
  EXPECT_EQ(p.crop.cols, 256);
  EXPECT_EQ(p.crop.input.size(), size_t(4) * 256 * 256);
  ASSERT_GT(p.grasps.size(), 3u);
  for (const Grasp& g : p.grasps) EXPECT_TRUE(g.center.r < 230 && g.center.c < 250) << g.center.r << ", " << g.center.c;
  for (int c = 0; c < 256; ++c) EXPECT_EQ(p.maps.q.at(240, c), 0.0f);
}

// --scale 0.5 on a 448 frame equals the centre crop of the frame resized by hand, grasps twice as large.
TEST(Framing, AScaleResizesTheFrameAndMapsTheGraspsBack) {
  auto model = tiny_model();
  cv::Mat rgb, depth, rgb_half, depth_half;
  random_frame(448, 448, rgb, depth, 5);
  cv::resize(rgb, rgb_half, cv::Size(224, 224), 0, 0, cv::INTER_AREA);
  cv::resize(depth, depth_half, cv::Size(224, 224), 0, 0, cv::INTER_NEAREST);
  const eval::EvalOptions o = every_peak();
  eval::Framing scaled = eval::parse_framing("center", 224);
  scaled.scale = 0.5;
  std::string note;
  const eval::PredictResult p = eval::predict_framed(*model, rgb, depth, scaled, o, &note);
  const eval::PredictResult half = eval::predict_framed(*model, rgb_half, depth_half, eval::parse_framing("center", 224), o);
  EXPECT_EQ(note.rfind("resized by 0.5 to 224 x 224, ", 0), 0u) << note;
  ASSERT_FALSE(half.grasps.empty());
  ASSERT_EQ(p.grasps.size(), half.grasps.size());
  for (size_t k = 0; k < p.grasps.size(); ++k) {
    EXPECT_EQ(p.grasps[k].center.r, 2 * half.grasps[k].center.r);
    EXPECT_EQ(p.grasps[k].center.c, 2 * half.grasps[k].center.c);
    EXPECT_EQ(p.grasps[k].length, 2 * half.grasps[k].length);
    EXPECT_EQ(p.grasps[k].angle, half.grasps[k].angle);
  }
  scaled.scale = -1;
  EXPECT_NE(error_of([&] { eval::predict_framed(*model, rgb, depth, scaled, o); }).find("--scale"), std::string::npos);
}

TEST(Framing, AFrameTooSmallForTheModeSaysWhatItNeeds) {
  auto model = tiny_model();
  cv::Mat rgb, depth;
  random_frame(200, 300, rgb, depth);
  const eval::EvalOptions o = every_peak();
  EXPECT_EQ(error_of([&] { eval::predict_framed(*model, rgb, depth, eval::parse_framing("tiles", 224), o); }),
            "expected a frame of at least one 224 px tile, got 300 x 200 (use 'whole')");
  EXPECT_EQ(error_of([&] { eval::predict_framed(*model, rgb, depth, eval::parse_framing("center", 224), o); }),
            "expected a crop of 32 px up to the 300 x 200 frame, got 224");
  EXPECT_EQ(error_of([&] { eval::predict_framed(*model, rgb, depth, eval::parse_framing("400,10", 224), o); }),
            "--crop: expected a pixel inside the 300 x 200 image, got x=400, y=10");
  EXPECT_NO_THROW(eval::predict_framed(*model, rgb, depth, eval::parse_framing("whole", 224), o));
}

// Real frames with the object off-centre (the first 12 shared Cornell images moved 130 px sideways
// and 85 px up or down, edges replicated, labels moved with them, as scripts/shifted_frames.py does):
// the default framing finds a grasp on the object (IoU > 0.25 with a moved label) on most of them,
// and on clearly more than the centre crop does. Measured on all 75 (docs/framing.md): tiles 47,
// centre 15.
TEST(Framing, OnOffCentreRealFramesTheDefaultFindsTheObject) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::filesystem::path weights = std::filesystem::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors";
  ASSERT_TRUE(std::filesystem::exists(weights)) << weights;
  auto model = nn::load_model(weights.string());
  const data::CornellDataset ds(root);
  ASSERT_GE(ds.size(), 12u);
  const eval::Framing default_framing;  // what predict and the ROS node use
  EXPECT_EQ(default_framing.mode, eval::FramingMode::kTiles);
  int found_default = 0, found_centre = 0;
  for (size_t i = 0; i < 12; ++i) {
    const int dx = (i % 2 ? -1 : 1) * 130, dy = (i / 2 % 2 ? -1 : 1) * 85;
    const auto images = ds.images(i);
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
    cv::Mat rgb, depth;
    cv::warpAffine(images->rgb, rgb, m, images->rgb.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    cv::warpAffine(images->depth, depth, m, images->depth.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    std::vector<GraspRect> moved;
    for (GraspRect g : ds.rects(i)) {
      bool inside = true;
      for (PointRC& p : g.pts) {
        p = {p.r + dy, p.c + dx};
        inside = inside && p.r >= 0 && p.r < rgb.rows && p.c >= 0 && p.c < rgb.cols;
      }
      if (inside) moved.push_back(g);
    }
    ASSERT_FALSE(moved.empty()) << ds.id(i);
    auto found = [&](const eval::Framing& f) {
      const eval::PredictResult p = eval::predict_framed(*model, rgb, depth, f, eval::EvalOptions{});
      return !p.grasps.empty() && eval::max_iou(p.grasps.front().to_rect(), moved) > 0.25;
    };
    found_default += found(default_framing);
    found_centre += found(eval::parse_framing("center", 224));
  }
  std::printf("off-centre frames: default framing %d/12, centre crop %d/12\n", found_default, found_centre);
  EXPECT_GE(found_default, 6) << "of 12; the centre crop: " << found_centre;
  EXPECT_GE(found_default, found_centre + 3) << "of 12";
}
