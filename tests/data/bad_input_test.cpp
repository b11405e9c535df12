// Bad dataset files raise grasp::Error naming the file (and line): missing, truncated, empty, malformed.
#include <gtest/gtest.h>

#include <fstream>

#include "common/check.h"
#include "data/cornell.h"
#include "data/image_io.h"
#include "data/jacquard.h"
#include "data/rect_io.h"
#include "data/sample.h"
#include "fixture_dataset.h"
#include "support/error_of.h"

using namespace grasp;
using namespace grasp::data;
using grasp::testing::Scratch;
using grasp::testing::write_text;

namespace {

using grasp::testing::error_of;

}  // namespace

TEST(BadInput, MissingImageFileIsNamedWhenTheDatasetOpens) {
  Scratch tmp("missing");
  grasp::testing::write_cornell_fixture(tmp.path(), 2);
  const auto depth = tmp.path() / "02/pcd0101d.tiff";
  std::filesystem::remove(depth);
  const std::string msg = error_of([&] { CornellDataset ds(tmp.path()); });
  EXPECT_NE(msg.find(depth.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] { read_rgb_image(tmp.path() / "nope.png"); }).find("nope.png"), std::string::npos);
  EXPECT_NE(error_of([&] { read_cornell_rects(tmp.path() / "nope.txt"); }).find("nope.txt"), std::string::npos);
}

TEST(BadInput, TruncatedPngIsNamedWhenDecoded) {
  Scratch tmp("truncated");
  grasp::testing::write_cornell_fixture(tmp.path(), 2);
  const auto png = tmp.path() / "01/pcd0100r.png";
  const auto size = std::filesystem::file_size(png);
  std::filesystem::resize_file(png, size / 3);
  const CornellDataset ds(tmp.path());  // opening only checks existence
  const std::string msg = error_of([&] { make_sample(ds, 0); });
  EXPECT_NE(msg.find(png.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  EXPECT_EQ(ds.cache().entries(), 0u);  // nothing cached for a failed decode
  EXPECT_NO_THROW(make_sample(ds, 1));
}

TEST(BadInput, EmptyLabelFileIsNamed) {
  Scratch tmp("empty");
  grasp::testing::write_cornell_fixture(tmp.path(), 2);
  const auto labels = tmp.path() / "02/pcd0101cpos.txt";
  write_text(labels, "");
  const std::string msg = error_of([&] { CornellDataset ds(tmp.path()); });
  EXPECT_NE(msg.find(labels.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
  // A file whose every rectangle is NaN is also refused (no crop centre).
  write_text(labels, "NaN NaN\n1 2\n3 4\n5 6\n");
  const std::string nan_msg = error_of([&] { CornellDataset ds(tmp.path()); });
  EXPECT_NE(nan_msg.find(labels.string()), std::string::npos) << nan_msg;
}

TEST(BadInput, NonNumericLineIsNamedWithItsLineNumber) {
  Scratch tmp("nonnumeric");
  const auto file = tmp.path() / "pcd0100cpos.txt";
  write_text(file, "253 319.7\n309 324\n307 350\n251 345.7\n255 324.8\n308 abc\n313 295\n260 287.8\n");
  const std::string msg = error_of([&] { read_cornell_rects(file); });
  EXPECT_NE(msg.find(file.string() + ":6"), std::string::npos) << msg;
  EXPECT_NE(msg.find("308 abc"), std::string::npos) << msg;
  write_text(file, "253 319.7 4\n309 324\n307 350\n251 345.7\n");
  EXPECT_NE(error_of([&] { read_cornell_rects(file); }).find(file.string() + ":1"), std::string::npos);
  write_text(file, "253 319.7\n309 324\n307 350\n251 345.7\n1 2\n");
  const std::string trailing = error_of([&] { read_cornell_rects(file); });
  EXPECT_NE(trailing.find(file.string() + ":5"), std::string::npos) << trailing;
  // Jacquard: x;y;theta;w;h.
  const auto grasps = tmp.path() / "0_obj_grasps.txt";
  write_text(grasps, "1;2;3;4;5\n1;2;x;4;5\n");
  const std::string jmsg = error_of([&] { read_jacquard_rects(grasps); });
  EXPECT_NE(jmsg.find(grasps.string() + ":2"), std::string::npos) << jmsg;
  write_text(grasps, "1;2;3;4\n");
  EXPECT_NE(error_of([&] { read_jacquard_rects(grasps); }).find(grasps.string() + ":1"), std::string::npos);
  write_text(grasps, "\n");
  EXPECT_NE(error_of([&] { read_jacquard_rects(grasps); }).find("empty"), std::string::npos);
}

TEST(BadInput, EmptyOrMislaidDatasetDirectories) {
  Scratch tmp("nodata");
  EXPECT_NE(error_of([&] { CornellDataset ds(tmp.path()); }).find("found none"), std::string::npos);
  EXPECT_NE(error_of([&] { JacquardDataset ds(tmp.path()); }).find("found none"), std::string::npos);
  EXPECT_NE(error_of([&] { CornellDataset ds(tmp.path() / "absent"); }).find("absent"), std::string::npos);
}

// Rectangles that cannot be a grasp (zero area, far outside the image) are dropped and reported
// with FILE:LINE; Cornell's NaN rows stay counted apart; a file left with none is refused.
TEST(BadInput, ImplausibleRectanglesAreDroppedWithFileAndLine) {
  Scratch tmp("implausible");
  const auto file = tmp.path() / "pcd0100cpos.txt";
  write_text(file,
             "253 319.7\n309 324\n307 350\n251 345.7\n"  // a real Cornell rectangle
             "100 100\n100 100\n100 100\n100 100\n"      // lines 5-8: zero area
             "NaN 1\n2 3\n4 5\n6 7\n"                    // lines 9-12: NaN, skipped as the reference does
             "5000 10\n5060 10\n5060 40\n5000 40\n");    // lines 13-16: far right of a 640-wide image
  RectReport report;
  const ImageDims image{640, 480};
  const auto rects = read_cornell_rects(file, &report, &image);
  ASSERT_EQ(rects.size(), 1u);
  EXPECT_EQ(report.nonfinite, 1u);
  ASSERT_EQ(report.dropped.size(), 2u);
  EXPECT_NE(report.dropped[0].find(file.string() + ":5: a rectangle of area 0 px^2"), std::string::npos) << report.dropped[0];
  EXPECT_NE(report.dropped[1].find(file.string() + ":13: a vertex at x 5000"), std::string::npos) << report.dropped[1];
  EXPECT_EQ(read_cornell_rects(file, nullptr, nullptr).size(), 2u);  // without the image size only the area counts

  const auto grasps = tmp.path() / "0_obj_grasps.txt";
  write_text(grasps, "100;100;0;40;20\n100;100;0;0;20\n-900;100;0;40;20\n");
  report = {};
  EXPECT_EQ(read_jacquard_rects(grasps, &report, &image).size(), 1u);
  ASSERT_EQ(report.dropped.size(), 2u);
  EXPECT_NE(report.dropped[0].find(grasps.string() + ":2: a rectangle of area 0"), std::string::npos) << report.dropped[0];
  EXPECT_NE(report.dropped[1].find(grasps.string() + ":3: a vertex"), std::string::npos) << report.dropped[1];

  // In a dataset: the image's declared size is used, the drops are listed, a file with none left is refused.
  grasp::testing::write_cornell_fixture(tmp.path() / "ds", 2);
  const auto labels = tmp.path() / "ds" / "01" / "pcd0100cpos.txt";
  std::ifstream in(labels);
  const std::string original((std::istreambuf_iterator<char>(in)), {});
  write_text(labels, original + "3000 10\n3060 10\n3060 40\n3000 40\n");
  CornellDataset ds(tmp.path() / "ds");
  ASSERT_EQ(ds.dropped_rects().size(), 1u);
  EXPECT_NE(ds.dropped_rects()[0].find(labels.string() + ":13: a vertex at x 3000"), std::string::npos)
      << ds.dropped_rects()[0];
  write_text(labels, "3000 10\n3060 10\n3060 40\n3000 40\n");
  const std::string none = error_of([&] { CornellDataset again(tmp.path() / "ds"); });
  EXPECT_NE(none.find("expected at least one usable rectangle"), std::string::npos) << none;
  EXPECT_NE(none.find(labels.string() + ":1: a vertex"), std::string::npos) << none;
}
