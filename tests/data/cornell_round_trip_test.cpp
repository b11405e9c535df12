// The Cornell rectangle format read and written back (data/rect_io: the one reader and the one writer):
// every shared Cornell label file comes back with the same corners, and train / eval read the same
// rectangles from the copy as from the original.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/check.h"
#include "data/rect_io.h"
#include "support/scratch.h"
#include "support/shared.h"

namespace fs = std::filesystem;
using namespace grasp;

namespace {

// The file's finite rectangles parsed here, independently of rect_io: "x y" per line, 4 lines each.
std::vector<GraspRect> parse_plainly(const fs::path& file) {
  std::ifstream in(file);
  std::vector<GraspRect> rects;
  GraspRect r;
  int k = 0;
  bool finite = true;
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string x, y;
    if (!(words >> x >> y)) continue;  // blank line
    const double cx = std::stod(x), cy = std::stod(y);
    finite = finite && std::isfinite(cx) && std::isfinite(cy);
    r.pts[k] = {cy, cx};
    if (++k == 4) {
      if (finite) rects.push_back(r);
      k = 0;
      finite = true;
    }
  }
  return rects;
}

void expect_same_corners(const std::vector<GraspRect>& a, const std::vector<GraspRect>& b, double tol, const fs::path& f) {
  ASSERT_EQ(a.size(), b.size()) << f;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(a[i].pts[k].r, b[i].pts[k].r, tol) << f << " rectangle " << i << " corner " << k;
      EXPECT_NEAR(a[i].pts[k].c, b[i].pts[k].c, tol) << f << " rectangle " << i << " corner " << k;
    }
}

}  // namespace

TEST(CornellRoundTrip, EverySharedLabelFileReadAndWrittenBackHasTheSameCorners) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch s("cornell_round_trip");
  size_t files = 0, rects = 0, nonfinite_total = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    const std::string name = entry.path().filename().string();
    const bool label = name.size() > 8 && (name.ends_with("cpos.txt") || name.ends_with("cneg.txt"));
    if (!label) continue;
    size_t nonfinite = 0;
    const std::vector<GraspRect> read = data::read_cornell_corners(entry.path(), &nonfinite);
    expect_same_corners(read, parse_plainly(entry.path()), 0.0, entry.path());  // not rounded on reading

    const fs::path copy = s.dir / name;
    std::ofstream(copy) << data::format_cornell_rects(read, data::kCornellDecimals);
    const std::vector<GraspRect> back = data::read_cornell_corners(copy);
    expect_same_corners(back, read, 0.5e-3, entry.path());  // Cornell's files have at most 3 decimals

    // What train / eval read (rounded corners, NaN rectangles skipped) is the same from the copy.
    if (name.ends_with("cpos.txt")) {
      const auto original = data::read_cornell_rects(entry.path()), copied = data::read_cornell_rects(copy);
      expect_same_corners(copied, original, 0.0, entry.path());
    }
    ++files;
    rects += read.size();
    nonfinite_total += nonfinite;
  }
  EXPECT_GE(files, 150u) << "the shared Cornell sample has 75 images, a cpos and a cneg file each";
  EXPECT_GT(rects, 500u);
  EXPECT_GT(nonfinite_total, 0u) << "pcd0132cpos.txt and pcd0165cpos.txt hold NaN rectangles (skipped, counted)";
}

TEST(CornellRoundTrip, AnEmptyFileIsNoRectanglesAndAMalformedLineNamesTheLine) {
  grasp::testing::Scratch s("cornell_corners");
  std::ofstream(s.dir / "pcd0100cneg.txt") << "\n";
  EXPECT_TRUE(data::read_cornell_corners(s.dir / "pcd0100cneg.txt").empty());
  std::ofstream(s.dir / "pcd0100cpos.txt") << "1 2\n3 4\n5 x\n7 8\n";
  try {
    data::read_cornell_corners(s.dir / "pcd0100cpos.txt");
    FAIL() << "a malformed line was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pcd0100cpos.txt:3"), std::string::npos) << e.what();
  }
  EXPECT_EQ(data::format_cornell_rects({}), "");
}
