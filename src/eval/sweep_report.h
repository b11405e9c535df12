// The split-ratio sweep's record: cells over folds and label draws, pooled accuracy with intervals, paired tests.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace grasp::eval {

// One finished cell of scripts/sweep_splits.sh: OUT/cells/kK_fF_METHOD_sS.
struct SweepCell {
  std::string name;      // kK_fF_METHOD_sS
  int fold = 0;          // 1-based
  double fraction = 0;
  std::string method;    // rginnet | ginnet_rgb | ginnet_rgbd | mean_teacher
  int seed = 0;
  int labelled = 0;      // labelled training images (split.txt)
  int correct = 0, images = 0;
  int best_epoch = 0;    // 1-based (the last epoch when no validation selects)
  double minutes = 0;    // training minutes (metrics.csv seconds, validation excluded)
  std::vector<std::pair<double, double>> wall;  // (start, end) of each training session, seconds (wall.txt)
  std::vector<std::pair<std::string, bool>> per_image;  // test image id -> hit (test_eval.json)
};

// A sweep folder: its protocol (OUT/sweep_protocol.txt: "protocol honest|paper, ...") and finished cells.
struct Sweep {
  std::filesystem::path out;
  std::string protocol = "honest";  // honest | paper
  std::string stamp;                // the whole line of sweep_protocol.txt ("" for an older sweep)
  std::vector<SweepCell> cells;     // sorted by fraction, method, seed, fold
  double vqvae_minutes = 0;         // the finished VQ-VAE pretrainings' training minutes (OUT/vqvae/*/metrics.csv)
  double synth_minutes = 0;         // the finished synthetic pretraining's (OUT/synth/pretrain/metrics.csv), if any
  std::vector<std::pair<double, double>> pretraining_wall;  // the pretrainings' sessions' (start, end), where recorded
};

// Reads OUT (the folder given to scripts/sweep_splits.sh) or OUT/cells. Throws naming the folder and
// the rule when a folder under cells/ is not named kK_fF_METHOD_sS, and naming the file when a
// finished cell's files are malformed; unfinished cells (no test_eval.json) are left out.
Sweep read_sweep(const std::filesystem::path& out_or_cells);

// Writes DIR/sweep.csv (a row per cell), DIR/sweep.md (the cells; per method and fraction the pooled
// accuracy with its Wilson interval and the mean +- sample std over runs; the paired comparisons with
// McNemar's exact test, a bootstrap interval and Holm's correction; the verdict; the compute; the
// paper's numbers apart), DIR/verdict.md and DIR/sweep.png.
struct SweepReport {
  std::string markdown;                          // what sweep.md holds
  std::vector<std::filesystem::path> written;    // the files, in that order
};
SweepReport write_sweep_report(const Sweep& sweep, const std::filesystem::path& dir);

}  // namespace grasp::eval
