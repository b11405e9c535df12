// Tests of the ASCII PCD reader, the point-cloud-to-depth mapping and `grasp convert-pcd`.
#include "data/pcd_depth.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "common/check.h"
#include "data/depth_fill.h"
#include "support/cli_run.h"

namespace fs = std::filesystem;
using namespace grasp::data;
using grasp::testing::CliRun;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;

namespace {

// A Cornell-like cloud: every pixel of a tilted plane except a hole pattern (every 7th index).
void write_cloud(const fs::path& file, int* count_out = nullptr) {
  std::ofstream out(file);
  std::string body;
  int count = 0;
  for (int i = 0; i < kCornellWidth * kCornellHeight; ++i) {
    if (i % 7 == 3) continue;
    const int r = i / kCornellWidth, c = i % kCornellWidth;
    const double x = 1000.0 + 0.5 * r, y = -320.0 + c, z = -100.0 + 0.25 * c;
    body += std::to_string(x) + " " + std::to_string(y) + " " + std::to_string(z) + " 0 " + std::to_string(i) + "\n";
    ++count;
  }
  out << "# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
      << "COUNT 1 1 1 1 1\nWIDTH " << count << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << count
      << "\nDATA ascii\n"
      << body;
  if (count_out) *count_out = count;
}

std::string error_of(const fs::path& file) {
  try {
    read_pcd(file);
  } catch (const grasp::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(PcdDepth, ParsesPointsAndMapsIndexToRowColNorm) {
  const Scratch scratch("pcd_parse");
  const fs::path& dir = scratch.dir;
  const fs::path file = dir / "pcd0100.txt";
  {
    std::ofstream out(file);
    out << "# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\n"
        << "TYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n"
        << "1924.064 -647.111 -119.4176 0 25547\n"
        << "3 4 0 4.2e6 641\n"
        << "600 0 800 0 307199\n";
  }
  const auto points = read_pcd(file);
  ASSERT_EQ(points.size(), 3u);
  EXPECT_EQ(points[0].index, 25547);
  EXPECT_FLOAT_EQ(points[0].x, 1924.064f);
  const cv::Mat depth = pcd_to_depth(points);
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.rows, 480);
  ASSERT_EQ(depth.cols, 640);
  const double n0 = std::sqrt(1924.064 * 1924.064 + 647.111 * 647.111 + 119.4176 * 119.4176) / 1000;
  EXPECT_NEAR(depth.at<float>(25547 / 640, 25547 % 640), n0, 1e-6);
  EXPECT_FLOAT_EQ(depth.at<float>(1, 1), 0.005f);      // index 641, |(3, 4, 0)| = 5 mm
  EXPECT_FLOAT_EQ(depth.at<float>(479, 639), 1.0f);    // |(600, 0, 800)| = 1000 mm
  EXPECT_EQ(cv::countNonZero(depth), 3);
}

TEST(PcdDepth, MalformedFilesNameFileAndLine) {
  const Scratch scratch("pcd_bad");
  const fs::path& dir = scratch.dir;
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  const std::string header = "FIELDS x y z rgb index\nPOINTS 2\nDATA ascii\n";
  std::string e = error_of(write("pcd0001.txt", header + "1 2 3 0 5\n1 2 abc 0 6\n"));
  EXPECT_NE(e.find("pcd0001.txt:5"), std::string::npos) << e;
  EXPECT_NE(e.find("abc"), std::string::npos) << e;
  e = error_of(write("pcd0002.txt", header + "1 2 3 0 5\n1 2 3 0 307200\n"));
  EXPECT_NE(e.find("pcd0002.txt:5"), std::string::npos) << e;
  EXPECT_NE(e.find("307200"), std::string::npos) << e;
  e = error_of(write("pcd0003.txt", header + "1 2 3 0 5\n"));
  EXPECT_NE(e.find("POINTS 2"), std::string::npos) << e;
  EXPECT_NE(e.find("found 1"), std::string::npos) << e;
  e = error_of(write("pcd0004.txt", "FIELDS x y z rgb index\nDATA binary\n"));
  EXPECT_NE(e.find("pcd0004.txt:2"), std::string::npos) << e;
  e = error_of(write("pcd0005.txt", header + "1 2 3 0 5\n1 2 3\n"));
  EXPECT_NE(e.find("pcd0005.txt:5"), std::string::npos) << e;
  e = error_of(dir / "missing.txt");
  EXPECT_NE(e.find("missing.txt"), std::string::npos) << e;
}

TEST(PcdDepth, FindsCornellPointCloudsButNotLabelFiles) {
  const Scratch scratch("pcd_find");
  const fs::path& dir = scratch.dir;
  fs::create_directories(dir / "01");
  fs::create_directories(dir / "02");
  for (const auto* name : {"01/pcd0101.txt", "01/pcd0100.txt", "01/pcd0100cpos.txt", "01/pcd0100cneg.txt",
                           "02/pcd0200.txt", "02/notes.txt", "pcd0050.txt"})
    std::ofstream(dir / name) << "\n";
  const auto files = find_pcd_files(dir);
  ASSERT_EQ(files.size(), 4u);
  EXPECT_EQ(files[0].filename(), "pcd0100.txt");
  EXPECT_EQ(files[1].filename(), "pcd0101.txt");
  EXPECT_EQ(files[2].filename(), "pcd0200.txt");
  EXPECT_EQ(files[3].filename(), "pcd0050.txt");
  EXPECT_EQ(pcd_sibling(files[0], "d.tiff"), dir / "01" / "pcd0100d.tiff");
}

TEST(PcdDepth, ConvertPcdCommandWritesFilledFloatTiff) {
  const Scratch scratch("pcd_cli");
  const fs::path dir = scratch / "cornell";  // the tree convert-pcd walks; run_grasp's logs stay outside
  fs::create_directories(dir / "01");
  int count = 0;
  write_cloud(dir / "01" / "pcd0100.txt", &count);
  const fs::path tiff = dir / "01" / "pcd0100d.tiff";
  const CliRun first = run_grasp(scratch, "convert-pcd " + dir.string());
  ASSERT_EQ(first.code, 0) << first.err;
  EXPECT_NE(first.out.find("convert-pcd: 1 depth images written, 0 skipped (inpaint filler)"), std::string::npos)
      << first.out;
  const cv::Mat depth = cv::imread(tiff.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.size(), cv::Size(640, 480));
  EXPECT_EQ(cv::countNonZero(missing_depth_mask(depth)), 0);
  const cv::Mat raw = pcd_to_depth(read_pcd(dir / "01" / "pcd0100.txt"));
  EXPECT_EQ(cv::countNonZero(raw), count);
  double max_known_diff = 0, max_hole_err = 0;
  for (int r = 0; r < 480; ++r)
    for (int c = 0; c < 640; ++c) {
      const double d = depth.at<float>(r, c);
      if (raw.at<float>(r, c) != 0) {
        max_known_diff = std::max(max_known_diff, std::abs(d - raw.at<float>(r, c)));
      } else {  // hole in a smooth surface: close to its neighbours
        const double nb = raw.at<float>(r, c == 639 ? c - 1 : c + 1);
        max_hole_err = std::max(max_hole_err, std::abs(d - nb));
      }
    }
  EXPECT_EQ(max_known_diff, 0.0);
  EXPECT_LT(max_hole_err, 0.005);
  // A second run skips the existing file: it says so, and the file is not rewritten (its modification
  // time, set an hour back first, stays exactly as it was).
  const fs::file_time_type an_hour_ago = fs::last_write_time(tiff) - std::chrono::hours(1);
  fs::last_write_time(tiff, an_hour_ago);
  const CliRun second = run_grasp(scratch, "convert-pcd " + dir.string());
  EXPECT_EQ(second.code, 0) << second.err;
  EXPECT_NE(second.out.find("convert-pcd: 0 depth images written, 1 skipped"), std::string::npos) << second.out;
  EXPECT_NE(second.err.find(tiff.string() + " exists, skipped"), std::string::npos) << second.err;
  EXPECT_EQ(fs::last_write_time(tiff), an_hour_ago);
  // Colorization without the RGB image is an error.
  const std::string color = "convert-pcd " + dir.string() + " --filler colorization --overwrite";
  const CliRun no_rgb = run_grasp(scratch, color);
  EXPECT_NE(no_rgb.code, 0);
  EXPECT_NE(no_rgb.err.find("pcd0100r.png"), std::string::npos) << no_rgb.err;
  cv::Mat guide(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  ASSERT_TRUE(cv::imwrite((dir / "01" / "pcd0100r.png").string(), guide));
  const CliRun colorize = run_grasp(scratch, color);
  ASSERT_EQ(colorize.code, 0) << colorize.err;
  EXPECT_NE(fs::last_write_time(tiff), an_hour_ago);  // --overwrite rewrites it
  const cv::Mat colorized = cv::imread(tiff.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(colorized.type(), CV_32FC1);
  EXPECT_EQ(cv::countNonZero(missing_depth_mask(colorized)), 0);
  EXPECT_EQ(cv::countNonZero((colorized != raw) & (raw != 0)), 0);
}
