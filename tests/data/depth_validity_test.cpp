// Missing depth (NaN, Inf, negative, 16-bit zeros): counted, refused below the valid fraction with the
// file and the fraction named, filled elsewhere with every valid pixel kept, and reported per image.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>

#include "common/check.h"
#include "data/depth_validity.h"
#include "data/image_io.h"
#include "data/open_dataset.h"
#include "fixture_dataset.h"
#include "support/shared.h"
#include "support/error_of.h"

namespace {

using namespace grasp;
using namespace grasp::data;
namespace fs = std::filesystem;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A smooth, strictly positive depth ramp [rows, cols] with a zero patch (a valid value in a float image).
cv::Mat ramp(int rows, int cols) {
  cv::Mat d(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) d.at<float>(r, c) = 0.5f + 0.001f * float(r) + 0.002f * float(c);
  d(cv::Rect(0, 0, 3, 3)).setTo(0.0f);
  return d;
}

bool identical(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where) {
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.cols; ++c)
      if (where.at<uint8_t>(r, c) && std::memcmp(&a.at<float>(r, c), &b.at<float>(r, c), sizeof(float)) != 0) return false;
  return true;
}

using grasp::testing::error_of;

}  // namespace

TEST(DepthValidity, CountsNaNInfAndNegativesButNotZeros) {
  cv::Mat d = ramp(10, 20);  // 200 pixels, 9 of them 0
  d.at<float>(5, 5) = kNaN;
  d.at<float>(5, 6) = kInf;
  d.at<float>(5, 7) = -kInf;
  d.at<float>(6, 6) = -0.25f;
  const DepthValidity v = measure_depth_validity(d);
  EXPECT_EQ(v.pixels, 200);
  EXPECT_EQ(v.nonfinite, 3);
  EXPECT_EQ(v.negative, 1);
  EXPECT_DOUBLE_EQ(v.valid_fraction(), 196.0 / 200.0);
  EXPECT_EQ(cv::countNonZero(invalid_depth_mask(d)), 4);
}

TEST(DepthValidity, AFullyValidImageIsNotTouched) {
  cv::Mat d = ramp(12, 16);
  const cv::Mat before = d.clone();
  const float* data = d.ptr<float>();
  EXPECT_EQ(repair_depth(d, "x.tiff", kDefaultMinValidDepth), "");
  EXPECT_EQ(d.ptr<float>(), data);
  EXPECT_EQ(cv::norm(d, before, cv::NORM_INF), 0.0);
}

TEST(DepthValidity, MissingPixelsAreFilledEveryValidPixelKeptAndAWarningNamesTheFile) {
  cv::Mat d = ramp(40, 60);
  const cv::Mat before = d.clone();
  d(cv::Rect(20, 10, 8, 6)).setTo(kNaN);  // a hole inside the ramp
  d.at<float>(30, 40) = -1.0f;
  d.at<float>(0, 59) = kInf;
  const cv::Mat invalid = invalid_depth_mask(d);
  const std::string warning = repair_depth(d, "scene/pcd0001d.tiff", kDefaultMinValidDepth);
  EXPECT_NE(warning.find("scene/pcd0001d.tiff"), std::string::npos) << warning;
  EXPECT_NE(warning.find("50 of 2400 pixels missing"), std::string::npos) << warning;
  EXPECT_NE(warning.find("filled"), std::string::npos) << warning;
  EXPECT_EQ(cv::countNonZero(invalid_depth_mask(d)), 0);
  EXPECT_TRUE(identical(d, before, invalid == 0));  // the zeros too: they are values
  // The hole is filled from its surroundings: within the ramp's range there.
  for (int r = 10; r < 16; ++r)
    for (int c = 20; c < 28; ++c) {
      EXPECT_GT(d.at<float>(r, c), 0.5f + 0.001f * 9 + 0.002f * 19 - 1e-3f) << r << "," << c;
      EXPECT_LT(d.at<float>(r, c), 0.5f + 0.001f * 16 + 0.002f * 28 + 1e-3f) << r << "," << c;
    }
}

TEST(DepthValidity, AnImageBelowTheValidFractionIsRefusedWithTheFileAndTheFraction) {
  cv::Mat all_nan(30, 30, CV_32F, cv::Scalar(kNaN));
  const std::string e = error_of([&] { repair_depth(all_nan, "broken/d.tiff", kDefaultMinValidDepth); });
  EXPECT_NE(e.find("broken/d.tiff"), std::string::npos) << e;
  EXPECT_NE(e.find("0.0 % of the pixels are valid depth, expected at least 1.0 %"), std::string::npos) << e;
  EXPECT_NE(e.find("900 of 900 pixels missing: 900 NaN/Inf;"), std::string::npos) << e;

  cv::Mat sparse(100, 100, CV_32F, cv::Scalar(kNaN));
  for (int i = 0; i < 50; ++i) sparse.at<float>(i, i) = 0.7f;  // 0.5 % valid
  EXPECT_NE(error_of([&] { repair_depth(sparse, "s.tiff", 0.01); }).find("0.5 % of the pixels"), std::string::npos);
  cv::Mat copy = sparse.clone();
  EXPECT_NE(repair_depth(copy, "s.tiff", 0.004), "");  // under a lower threshold it is filled
  EXPECT_EQ(measure_depth_validity(copy).missing(), 0);
}

TEST(DepthValidity, AModelThatReadsNoDepthGetsZerosForAnEmptyImage) {
  cv::Mat all_nan(8, 8, CV_32F, cv::Scalar(kNaN));
  const std::string w = repair_depth(all_nan, "d.tiff", 0.0);
  EXPECT_NE(w.find("no valid pixel"), std::string::npos) << w;
  EXPECT_EQ(cv::countNonZero(all_nan), 0);
}

TEST(DepthValidity, SixteenBitZerosAreNoReturnAndReadAsMissing) {
  grasp::testing::Scratch dir("depth16");
  cv::Mat mm(20, 20, CV_16U, cv::Scalar(800));
  mm(cv::Rect(0, 0, 5, 4)).setTo(0);
  const fs::path file = dir.path() / "d.png";
  ASSERT_TRUE(cv::imwrite(file.string(), mm));
  const cv::Mat d = read_depth_image(file);
  const DepthValidity v = measure_depth_validity(d);
  EXPECT_EQ(v.nonfinite, 20);
  EXPECT_FLOAT_EQ(d.at<float>(10, 10), 0.8f);
}

// The dataset path: an all-NaN depth image is an error naming it, a partly NaN one is filled and
// its warning travels with the decoded images; the threshold is the dataset's.
TEST(DepthValidity, DatasetImagesAreCheckedFilledAndWarned) {
  grasp::testing::Scratch dir("depth_dataset");
  grasp::testing::write_cornell_fixture(dir.path(), 3);
  const fs::path broken = dir.path() / "01" / "pcd0100d.tiff", holed = dir.path() / "02" / "pcd0101d.tiff";
  ASSERT_TRUE(cv::imwrite(broken.string(), cv::Mat(480, 640, CV_32F, cv::Scalar(kNaN))));
  cv::Mat d = cv::imread(holed.string(), cv::IMREAD_UNCHANGED);
  d(cv::Rect(0, 0, 64, 48)).setTo(kNaN);  // 1 % missing
  ASSERT_TRUE(cv::imwrite(holed.string(), d));

  DatasetSpec spec;
  spec.root = dir.path();
  const auto ds = open_dataset(spec);
  EXPECT_DOUBLE_EQ(ds->min_valid_depth(), kDefaultMinValidDepth);
  const std::string e = error_of([&] { ds->images(ds->index_of("pcd0100")); });
  EXPECT_NE(e.find(broken.string()), std::string::npos) << e;
  EXPECT_NE(e.find("0.0 % of the pixels are valid"), std::string::npos) << e;
  const auto holed_images = ds->images(ds->index_of("pcd0101"));
  ASSERT_EQ(holed_images->warnings.size(), 1u);
  EXPECT_NE(holed_images->warnings[0].find("1.0 % missing"), std::string::npos) << holed_images->warnings[0];
  EXPECT_EQ(measure_depth_validity(holed_images->depth).missing(), 0);
  EXPECT_TRUE(ds->images(ds->index_of("pcd0102"))->warnings.empty());

  spec.min_valid_depth = 0;  // a model that reads no depth
  const auto rgb_only = open_dataset(spec);
  EXPECT_FALSE(rgb_only->images(rgb_only->index_of("pcd0100"))->warnings.empty());
  EXPECT_THROW(rgb_only->set_min_valid_depth(1.5), Error);
}

TEST(DepthValidity, GreyAndFourChannelColourAreConvertedAndSaySo) {
  grasp::testing::Scratch dir("rgb_formats");
  const fs::path grey = dir.path() / "g.png", bgra = dir.path() / "a.png", deep = dir.path() / "d16.png";
  ASSERT_TRUE(cv::imwrite(grey.string(), cv::Mat(4, 4, CV_8UC1, cv::Scalar(9))));
  ASSERT_TRUE(cv::imwrite(bgra.string(), cv::Mat(4, 4, CV_8UC4, cv::Scalar(1, 2, 3, 4))));
  ASSERT_TRUE(cv::imwrite(deep.string(), cv::Mat(4, 4, CV_16UC3, cv::Scalar(1000, 2000, 3000))));
  std::string note;
  const cv::Mat g = read_rgb_image(grey, &note);
  EXPECT_EQ(g.at<cv::Vec3b>(0, 0), cv::Vec3b(9, 9, 9));
  EXPECT_NE(note.find("grey"), std::string::npos) << note;
  const cv::Mat a = read_rgb_image(bgra, &note);
  EXPECT_EQ(a.at<cv::Vec3b>(0, 0), cv::Vec3b(3, 2, 1));  // RGB order
  EXPECT_NE(note.find("alpha dropped"), std::string::npos) << note;
  EXPECT_NE(error_of([&] { read_rgb_image(deep); }).find("16-bit"), std::string::npos);
}

// The real fixtures carry no missing pixel, so the parity of the reference pipeline is untouched.
TEST(DepthValidity, EverySharedDepthImageIsFullyValid) {
  GRASP_SHARED_FILE(cornell, "data/cornell");
  GRASP_SHARED_FILE(jacquard, "data/jacquard");
  for (const fs::path& root : {cornell, jacquard}) {
    DatasetSpec spec;
    spec.root = root;
    const auto ds = open_dataset(spec);
    for (size_t i = 0; i < ds->size(); ++i)
      EXPECT_TRUE(ds->images(i)->warnings.empty()) << ds->id(i) << ": " << ds->images(i)->warnings.front();
  }
}
