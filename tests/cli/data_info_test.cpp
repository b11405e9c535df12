// `grasp data-info` on the real Cornell images: image and rectangle counts, split sizes, --list and
// --write-split, checked against counts taken from the files themselves; --vis label sheets on
// synthetic and on the real images.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "data/cornell.h"
#include "data/rect_io.h"
#include "eval/visualize.h"
#include "support/cli_run.h"
#include "support/shared.h"

namespace fs = std::filesystem;
using namespace grasp::testing;

namespace {

// Counted from a cpos file: a rectangle is 4 "x y" lines; one with a NaN corner is skipped.
struct RectCount {
  size_t usable = 0, with_nan = 0;
};

RectCount count_rects(const fs::path& cpos) {
  std::ifstream in(cpos);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
  RectCount n;
  for (size_t i = 0; i + 3 < lines.size(); i += 4) {
    bool finite = true;
    for (size_t k = 0; k < 4; ++k) {
      std::istringstream xy(lines[i + k]);
      double x = NAN, y = NAN;
      xy >> x >> y;
      finite = finite && std::isfinite(x) && std::isfinite(y);
    }
    ++(finite ? n.usable : n.with_nan);
  }
  return n;
}

// id (pcdNNNN) -> its rectangles, for every pcdNNNNcpos.txt with its r.png and d.tiff beside it.
std::map<std::string, RectCount> cornell_images(const fs::path& root) {
  std::map<std::string, RectCount> images;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (name.size() != 15 || name.rfind("pcd", 0) != 0 || name.substr(7) != "cpos.txt") continue;
    const std::string id = name.substr(0, 7);
    const fs::path dir = e.path().parent_path();
    if (fs::exists(dir / (id + "r.png")) && fs::exists(dir / (id + "d.tiff"))) images[id] = count_rects(e.path());
  }
  return images;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

bool has_line(const std::string& text, const std::string& line) {
  const auto lines = lines_of(text);
  return std::find(lines.begin(), lines.end(), line) != lines.end();
}

// Size of a --vis sheet of `panels` panels of images `cols` x `rows` in a grid of `columns` columns.
cv::Size sheet_size(int panels, int columns, int cols, int rows) {
  const cv::Size image = grasp::eval::label_tile_image_size(cols, rows, 256);
  const int tile_h = image.height + grasp::eval::kLabelCaptionHeight, grid_rows = (panels + columns - 1) / columns;
  const int gap = grasp::eval::kSheetGap;
  return {columns * image.width + (columns - 1) * gap,
          grasp::eval::kSheetTitleHeight + grid_rows * tile_h + (grid_rows - 1) * gap};
}

// Green pixels within 2 px of the midpoint of rects[0]'s jaw edge p1->p2 in the sheet's
// first panel (an image of `cols` columns and `rows` rows drawn 256 px on its longer side).
int green_at_first_jaw(const cv::Mat& sheet, const std::vector<grasp::GraspRect>& rects, int cols, int rows) {
  if (rects.empty()) return -1;
  const double scale = double(grasp::eval::label_tile_image_size(cols, rows, 256).width) / cols;
  const auto& p = rects.front().pts;
  const double r = (p[1].r + p[2].r) / 2, c = (p[1].c + p[2].c) / 2;
  const int y = grasp::eval::kSheetTitleHeight + int(std::lround((r + 0.5) * scale - 0.5));
  const int x = int(std::lround((c + 0.5) * scale - 0.5));
  int n = 0;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const cv::Vec3b v = sheet.at<cv::Vec3b>(y + dy, x + dx);  // BGR
      n += v[1] > 150 && v[0] < 80 && v[2] < 80;
    }
  return n;
}

}  // namespace

TEST(DataInfoCli, VisDrawsOnePanelPerImageWithItsLabels) {
  const Scratch s("data_info_vis");
  const fs::path data = s / "data";
  ASSERT_EQ(run_grasp(s, "synth --out " + data.string() + " --n 3 --seed 2").code, 0);
  const cv::Mat first = cv::imread((data / "01" / "pcd0100r.png").string());
  ASSERT_FALSE(first.empty());

  const fs::path out = s / "labels.png";
  const CliRun r = run_grasp(s, "data-info --data " + data.string() + " --vis " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(has_line(r.out, "wrote " + out.string() + ": 3 panels (pcd0100..pcd0102)")) << r.out;
  const cv::Mat sheet = cv::imread(out.string());
  ASSERT_FALSE(sheet.empty()) << out;
  EXPECT_EQ(sheet.size(), sheet_size(3, 2, first.cols, first.rows));  // 3 panels: 2 columns, 2 rows
  EXPECT_GE(green_at_first_jaw(sheet, grasp::data::read_cornell_rects(data / "01" / "pcd0100cpos.txt"), first.cols, first.rows), 3);

  // More images than --vis-per-sheet: OUT_1.png, OUT_2.png, ... and a line saying so; OUT itself not written.
  const fs::path paged = s / "paged.png";
  const CliRun p = run_grasp(s, "data-info --data " + data.string() + " --vis " + paged.string() + " --vis-per-sheet 2");
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_TRUE(has_line(p.out, "wrote " + (s / "paged_1.png").string() + ": 2 panels (pcd0100..pcd0101)")) << p.out;
  EXPECT_TRUE(has_line(p.out, "wrote " + (s / "paged_2.png").string() + ": 1 panel (pcd0102)")) << p.out;
  EXPECT_TRUE(has_line(p.out, "vis: 3 images on 2 sheets of up to 2 panels (--vis-per-sheet)")) << p.out;
  EXPECT_FALSE(fs::exists(paged));
  EXPECT_EQ(cv::imread((s / "paged_1.png").string()).size(), sheet_size(2, 2, first.cols, first.rows));
  EXPECT_EQ(cv::imread((s / "paged_2.png").string()).size(), sheet_size(1, 1, first.cols, first.rows));

  const CliRun bad = run_grasp(s, "data-info --data " + data.string() + " --vis " + (s / "labels.txt").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--vis: expected a .png or .jpg file name"), std::string::npos) << bad.err;
}

TEST(DataInfoCli, VisOfTheCornellImagesPagesIntoSheetsOf64) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const size_t n = cornell_images(root).size();
  const size_t sheets = (n + 63) / 64;
  const Scratch s("data_info_vis_cornell");
  const fs::path out = s / "cornell.png";
  const CliRun r = run_grasp(s, "data-info --data " + root.string() + " --vis " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(has_line(r.out, "vis: " + std::to_string(n) + " images on " + std::to_string(sheets) +
                                  " sheets of up to 64 panels (--vis-per-sheet)"))
      << r.out;
  for (size_t k = 1; k <= sheets; ++k)
    EXPECT_TRUE(fs::exists(s / ("cornell_" + std::to_string(k) + ".png"))) << k;
  const fs::path first_labels = grasp::data::find_cornell_label_files(root).front();
  const std::string id = first_labels.filename().string().substr(0, 7);
  const cv::Mat image = cv::imread((first_labels.parent_path() / (id + "r.png")).string());
  ASSERT_FALSE(image.empty());
  const cv::Mat sheet = cv::imread((s / "cornell_1.png").string());
  ASSERT_FALSE(sheet.empty());
  EXPECT_EQ(sheet.size(), sheet_size(64, 8, image.cols, image.rows));  // 64 panels: 8 x 8
  EXPECT_GE(green_at_first_jaw(sheet, grasp::data::read_cornell_rects(first_labels), image.cols, image.rows), 3) << id;
}

TEST(DataInfoCli, VisOfTheJacquardImagesDrawsTheirGrasps) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  const Scratch s("data_info_vis_jacquard");
  const fs::path out = s / "jacquard.png";
  const CliRun r = run_grasp(s, "data-info --data " + root.string() + " --dataset jacquard --vis " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = lines_of(r.out);
  const auto wrote = std::find_if(lines.begin(), lines.end(), [](const std::string& l) { return l.rfind("wrote ", 0) == 0; });
  ASSERT_NE(wrote, lines.end()) << r.out;
  const size_t open = wrote->find(" panels ("), dots = wrote->find("..");
  ASSERT_NE(open, std::string::npos) << *wrote;
  const int panels = std::stoi(wrote->substr(wrote->find(": ") + 2));
  const std::string id = wrote->substr(open + 9, dots - open - 9);  // "<view>_<object>"
  const std::string object = id.substr(id.find('_') + 1);
  const cv::Mat image = cv::imread((root / object / (id + "_RGB.png")).string());
  ASSERT_FALSE(image.empty()) << id;
  const int columns = int(std::ceil(std::sqrt(double(panels))));
  const cv::Mat sheet = cv::imread(out.string());
  ASSERT_FALSE(sheet.empty());
  EXPECT_EQ(sheet.size(), sheet_size(panels, columns, image.cols, image.rows));
  EXPECT_GE(green_at_first_jaw(sheet, grasp::data::read_jacquard_rects(root / object / (id + "_grasps.txt")), image.cols,
                               image.rows),
            3)
      << id;
}

TEST(DataInfoCli, CornellCountsAndSequentialSplitMatchTheFiles) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const auto images = cornell_images(root);
  ASSERT_GT(images.size(), 10u);
  size_t usable = 0, with_nan = 0;
  for (const auto& [id, n] : images) usable += n.usable, with_nan += n.with_nan;
  const size_t n = images.size(), train = size_t(std::floor(0.9 * double(n)));  // seq:F: the first floor(F n)

  const Scratch s("data_info");
  const fs::path split_file = s / "split.txt";
  const CliRun r = run_grasp(s, "data-info --data " + root.string() + " --split seq:0.9 --list --write-split " +
                                    split_file.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(has_line(r.out, "dataset: cornell")) << r.out;
  EXPECT_TRUE(has_line(r.out, "images: " + std::to_string(n))) << r.out;
  EXPECT_TRUE(has_line(r.out, "positive rectangles: " + std::to_string(usable) + " (" + std::to_string(with_nan) +
                                  " with NaN skipped)"))
      << r.out;
  EXPECT_TRUE(has_line(r.out, "split seq:0.9: train " + std::to_string(train) + ", test " + std::to_string(n - train)))
      << r.out;
  // --list: one line per image in id order, "ID RECTS SIDE", the first floor(0.9 n) ids on the train side.
  size_t k = 0;
  for (const auto& [id, count] : images) {
    const std::string side = k++ < train ? "train" : "test";
    EXPECT_TRUE(has_line(r.out, id + " " + std::to_string(count.usable) + " " + side)) << id << " in\n" << r.out;
  }
  // --write-split: the same sides as "train ID" / "test ID" lines.
  const std::string written = slurp(split_file);
  k = 0;
  for (const auto& [id, count] : images) EXPECT_TRUE(has_line(written, (k++ < train ? "train " : "test ") + id)) << id;
  EXPECT_EQ(std::count(written.begin(), written.end(), '\n'), std::ptrdiff_t(n + 1)) << written;  // + the comment
}

TEST(DataInfoCli, FoldSplitWithLabelFractionReportsItsSizes) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const size_t n = cornell_images(root).size();
  const size_t test = 2 * n / 5 - n / 5, train = n - test;  // fold 2 of 5: ids [floor(n/5), floor(2n/5))
  const size_t labelled = size_t(std::floor(0.5 * double(train)));  // train:F:SEED: floor(F x training images)
  const Scratch s("data_info_fold");
  const CliRun r = run_grasp(s, "data-info --data " + root.string() + " --split fold:2/5:3 --labels train:0.5:1");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(has_line(r.out, "split fold:2/5:3: train " + std::to_string(train) + ", test " + std::to_string(test)))
      << r.out;
  EXPECT_TRUE(has_line(r.out, "labels train:0.5:1: " + std::to_string(labelled) + " labelled training images")) << r.out;
}

TEST(DataInfoCli, BadSplitSpecIsAOneLineError) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const Scratch s("data_info_bad");
  const CliRun r = run_grasp(s, "data-info --data " + root.string() + " --split fold:9/5");
  EXPECT_EQ(r.code, 2);  // bad input
  EXPECT_NE(r.err.find("grasp: error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("fold:9/5"), std::string::npos) << r.err;
}
