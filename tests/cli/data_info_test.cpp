// `grasp data-info` on the real Cornell images: image and rectangle counts, split sizes, --list and
// --write-split, checked against counts taken from the files themselves.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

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

}  // namespace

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
