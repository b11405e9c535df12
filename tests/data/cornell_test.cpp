// Cornell loader on the real shared files: layout, sorted ids, NaN rectangles, decode-once cache.
#include "data/cornell.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/check.h"
#include "data/rect_io.h"
#include "data/sample.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::data;

namespace {

size_t count_lines(const std::filesystem::path& f) {
  std::ifstream in(f);
  size_t n = 0;
  for (std::string line; std::getline(in, line);)
    if (line.find_first_not_of(" \t\r") != std::string::npos) ++n;
  return n;
}

size_t count_nan_rects(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
  size_t n = 0;
  for (size_t i = 0; i + 3 < lines.size(); i += 4) {
    bool nan = false;
    for (size_t k = 0; k < 4; ++k) nan = nan || lines[i + k].find("NaN") != std::string::npos;
    n += nan;
  }
  return n;
}

}  // namespace

TEST(Cornell, Loads75SortedSamplesWithTheirFiles) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  ASSERT_EQ(ds.size(), 75u);
  EXPECT_EQ(ds.name(), "cornell");
  for (size_t i = 0; i < ds.size(); ++i) {
    char want[16];
    std::snprintf(want, sizeof want, "pcd%04zu", 100 + i);
    EXPECT_EQ(ds.id(i), want);
    EXPECT_EQ(ds.entry(i).rgb.filename().string(), std::string(want) + "r.png");
    EXPECT_EQ(ds.entry(i).depth.filename().string(), std::string(want) + "d.tiff");
    // Every non-NaN rectangle of the file is kept, in order.
    EXPECT_EQ(ds.rects(i).size(), count_lines(ds.entry(i).labels) / 4 - count_nan_rects(ds.entry(i).labels)) << want;
  }
  EXPECT_EQ(ds.index_of("pcd0132"), 32u);
  EXPECT_EQ(ds.skipped_rects(), count_nan_rects(root / "01/pcd0132cpos.txt") + count_nan_rects(root / "01/pcd0165cpos.txt"));
  EXPECT_THROW(ds.index_of("pcd9999"), Error);
}

TEST(Cornell, NaNRectanglesAreSkippedButTheirLinesConsumed) {
  GRASP_SHARED_FILE(root, "data/cornell");
  for (const char* name : {"01/pcd0132cpos.txt", "01/pcd0165cpos.txt"}) {
    const auto file = root / name;
    const size_t nan_rects = count_nan_rects(file);
    EXPECT_GT(nan_rects, 0u) << name;
    const auto rects = read_cornell_rects(file);
    EXPECT_EQ(rects.size(), count_lines(file) / 4 - nan_rects) << name;
    for (const auto& r : rects)
      for (const auto& p : r.pts) {
        EXPECT_TRUE(std::isfinite(p.r) && std::isfinite(p.c));
        EXPECT_EQ(p.r, std::round(p.r));
      }
  }
}

TEST(Cornell, VerticesAreRoundedRowColumn) {
  GRASP_SHARED_FILE(root, "data/cornell");
  // First rectangle of pcd0100cpos.txt: "253 319.7", "309 324", "307 350", "251 345.7".
  const auto rects = read_cornell_rects(root / "01/pcd0100cpos.txt");
  ASSERT_FALSE(rects.empty());
  EXPECT_EQ(rects[0].pts[0].r, 320);
  EXPECT_EQ(rects[0].pts[0].c, 253);
  EXPECT_EQ(rects[0].pts[1].r, 324);
  EXPECT_EQ(rects[0].pts[1].c, 309);
  EXPECT_EQ(rects[0].pts[3].r, 346);
  EXPECT_EQ(rects[0].pts[3].c, 251);
}

TEST(Cornell, ImagesAreDecodedOnceAndCached) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  const auto a = ds.images(3);
  const auto b = ds.images(3);
  EXPECT_EQ(a.get(), b.get());
  EXPECT_EQ(ds.cache().misses(), 1u);
  EXPECT_EQ(ds.cache().hits(), 1u);
  EXPECT_EQ(a->rgb.type(), CV_8UC3);
  EXPECT_EQ(a->rgb.rows, 480);
  EXPECT_EQ(a->rgb.cols, 640);
  EXPECT_EQ(a->depth.type(), CV_32FC1);
  // Depth in metres: filled (no zeros), the table roughly 0.5-2 m from the camera.
  double lo = 0, hi = 0;
  cv::minMaxLoc(a->depth, &lo, &hi);
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 3.0);
}

TEST(Cornell, CacheBudgetEvictsLeastRecentlyUsed) {
  GRASP_SHARED_FILE(root, "data/cornell");
  CornellOptions opt;
  opt.cache_bytes = 3 * (640 * 480 * 7) + 10;  // three images (RGB 3 B + depth 4 B per pixel)
  const CornellDataset ds(root, opt);
  for (size_t i = 0; i < 5; ++i) ds.images(i);
  EXPECT_EQ(ds.cache().entries(), 3u);
  EXPECT_LE(ds.cache().bytes(), opt.cache_bytes);
  ds.images(4);  // still cached
  EXPECT_EQ(ds.cache().hits(), 1u);
  ds.images(0);  // evicted earlier: decoded again
  EXPECT_EQ(ds.cache().misses(), 6u);
}

TEST(Cornell, EverySampleHasTheReferenceShapesAndRanges) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  for (size_t i = 0; i < ds.size(); i += 7) {
    const Sample s = make_sample(ds, i);
    ASSERT_EQ(s.input.size(), 4u * 224 * 224);
    ASSERT_EQ(s.target.size(), 4u * 224 * 224);
    EXPECT_EQ(s.gt.size(), ds.rects(i).size());
    const PointRC c = grasp_center(ds.rects(i));
    EXPECT_EQ(s.crop_left, std::max(0, std::min(int(c.c) - 112, 640 - 224)));
    EXPECT_EQ(s.crop_top, std::max(0, std::min(int(c.r) - 112, 480 - 224)));
    double pos = 0;
    for (size_t k = 0; k < 224 * 224; ++k) {
      EXPECT_LE(std::abs(s.input[k]), 1.0f);
      pos += s.target[k];
    }
    EXPECT_GT(pos, 0) << s.id;
  }
  SampleOptions depth_only;
  depth_only.channels = InputChannels::kDepth;
  const Sample d = make_sample(ds, 0, {}, depth_only);
  const Sample full = make_sample(ds, 0);
  ASSERT_EQ(d.input.size(), 224u * 224);
  EXPECT_TRUE(std::equal(d.input.begin(), d.input.end(), full.input.begin()));
  SampleOptions rgb_only;
  rgb_only.channels = InputChannels::kRgb;
  const Sample r = make_sample(ds, 0, {}, rgb_only);
  ASSERT_EQ(r.input.size(), 3u * 224 * 224);
  EXPECT_TRUE(std::equal(r.input.begin(), r.input.end(), full.input.begin() + 224 * 224));
}

// Self-training's pseudo-labels: relabel replaces one image's rectangles, and its sample (crop and
// targets) follows them; the other images keep theirs.
TEST(Cornell, RelabelReplacesOneImagesRectanglesAndItsSampleFollows) {
  GRASP_SHARED_FILE(root, "data/cornell");
  CornellDataset ds(root);
  const std::vector<GraspRect> before = ds.rects(3), other = ds.rects(4);
  const Sample s0 = make_sample(ds, 3);
  GraspRect moved = before.front();
  for (auto& p : moved.pts) p = {p.r + 40, p.c - 30};
  ds.relabel(3, {moved});
  ASSERT_EQ(ds.rects(3).size(), 1u);
  EXPECT_EQ(ds.rects(3).front().pts[0].r, moved.pts[0].r);
  EXPECT_EQ(ds.rects(4).size(), other.size());
  const Sample s1 = make_sample(ds, 3);
  EXPECT_NE(s1.crop_top, s0.crop_top);  // the crop is centred on the new rectangle
  EXPECT_NE(s1.target, s0.target);
  EXPECT_THROW(ds.relabel(3, {}), Error);
  EXPECT_THROW(ds.relabel(ds.size(), {moved}), Error);
}
