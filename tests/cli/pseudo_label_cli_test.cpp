// `grasp pseudo-label`: a model's confident grasps on its own training images recover their labels,
// the threshold filters, the folder written is a Cornell dataset whose files parse back, and bad
// input is one line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "data/cornell.h"
#include "data/rect_io.h"
#include "eval/rect_metric.h"
#include "support/cli_run.h"
#include "support/shared.h"

namespace fs = std::filesystem;
using namespace grasp;
using grasp::testing::CliRun;
using grasp::testing::expect_one_line_error;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;

namespace {

const char* const kIds[] = {"pcd0100", "pcd0101", "pcd0110", "pcd0120", "pcd0129", "pcd0150"};

std::string command(const fs::path& data, const fs::path& ids, const fs::path& out, const std::string& more = "") {
  return "pseudo-label --checkpoint " + (fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors").string() +
         " --data " + data.string() + " --split ids:" + ids.string() + " --out " + out.string() + more;
}

}  // namespace

// The committed model saw these images with their labels: its pseudo-labels should land on them.
TEST(PseudoLabelCli, AModelsPseudoLabelsOnItsTrainingImagesRecoverTheirLabels) {
  GRASP_SHARED_FILE(root, "data/cornell");
  Scratch s("pseudo_label");
  {
    std::ofstream ids(s.dir / "ids.txt");
    for (const char* id : kIds) ids << "test " << id << "\n";
  }
  const CliRun r = run_grasp(s, command(root, s.dir / "ids.txt", s.dir / "out"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("6 of 6 images have a grasp above 0.5"), std::string::npos) << r.out;
  const data::CornellDataset real(root), pseudo(s.dir / "out");
  ASSERT_EQ(pseudo.size(), 6u);
  int on_a_label = 0;
  size_t total = 0;
  for (const char* id : kIds) {
    const auto rects = data::read_cornell_rects(s.dir / "out/01" / (std::string(id) + "cpos.txt"));
    ASSERT_FALSE(rects.empty()) << id;
    EXPECT_LE(rects.size(), 3u) << id;  // --top-k 3 by default
    total += rects.size();
    on_a_label += eval::max_iou(rects.front(), real.rects(real.index_of(id))) > 0.25;
  }
  EXPECT_GE(on_a_label, 5) << "of 6: the strongest pseudo-label on a real label";
  // The images are files of the folder (hard links or copies, no symbolic link out of it: grasp label opens it).
  for (const char* f : {"pcd0100r.png", "pcd0100d.tiff"}) {
    EXPECT_FALSE(fs::is_symlink(s.dir / "out/01" / f)) << f;
    EXPECT_TRUE(fs::is_regular_file(s.dir / "out/01" / f)) << f;
    EXPECT_EQ(fs::file_size(s.dir / "out/01" / f), fs::file_size(root / "01" / f)) << f;
  }
  EXPECT_NE(r.out.find("correct them with grasp label --data "), std::string::npos) << r.out;

  // A higher threshold keeps fewer rectangles.
  const CliRun strict = run_grasp(s, command(root, s.dir / "ids.txt", s.dir / "strict", " --threshold 0.9"));
  ASSERT_EQ(strict.code, 0) << strict.err;
  size_t kept = 0;
  for (const char* id : kIds) {
    const fs::path f = s.dir / "strict/01" / (std::string(id) + "cpos.txt");
    if (fs::exists(f)) kept += data::read_cornell_rects(f).size();
  }
  EXPECT_LT(kept, total);

  // Bad input: one line each; an existing folder of labels is never written over.
  expect_one_line_error(run_grasp(s, command(root, s.dir / "ids.txt", s.dir / "bad", " --threshold 1.5")),
                        "--threshold: expected a quality in (0, 1), got 1.5");
  expect_one_line_error(run_grasp(s, command(root, s.dir / "ids.txt", s.dir / "out")), "exists and is not an empty folder");
  expect_one_line_error(run_grasp(s, command(s.dir / "nowhere", s.dir / "ids.txt", s.dir / "x")),
                        "--data: expected a dataset folder");
}
