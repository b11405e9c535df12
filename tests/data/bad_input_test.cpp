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
