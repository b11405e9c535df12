// Many trainings through GNU parallel and Slurm: a tiny split-ratio sweep (scripts/sweep_splits.sh)
// and a tiny cross-validation (scripts/cross_validate.sh) run serially, through GNU parallel with two
// local "hosts" (':' twice in an sshloginfile) or --jobs 2, and through the printed Slurm job-array
// script run by hand task by task: every cell runs once and the summaries equal the serial run's.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli_run.h"
#include "support/tiny_sweep.h"

namespace {

namespace fs = std::filesystem;

using grasp::testing::CliRun;
using grasp::testing::run_command;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::slurp;

// In the script's order: fractions, then folds, then methods.
const std::vector<std::string> kCells = {"k1_f0.5_rginnet_s1", "k1_f0.5_ginnet_rgb_s1", "k1_f0.5_ginnet_rgbd_s1",
                                         "k2_f0.5_rginnet_s1", "k2_f0.5_ginnet_rgb_s1", "k2_f0.5_ginnet_rgbd_s1",
                                         "k1_f1_rginnet_s1",   "k1_f1_ginnet_rgb_s1",   "k1_f1_ginnet_rgbd_s1",
                                         "k2_f1_rginnet_s1",   "k2_f1_ginnet_rgb_s1",   "k2_f1_ginnet_rgbd_s1"};

// `ENV bash scripts/NAME ARGS` with this build's grasp.
CliRun run_script(const Scratch& s, const std::string& name, const std::string& args, const std::string& env = "") {
  return run_command(s, "GRASP=" + std::string(GRASP_BINARY) + " " + env + " bash " + GRASP_SOURCE_DIR + "/scripts/" +
                            name + " " + args);
}

// Every line of `text` without its last `n` comma-separated fields (the wall-time columns).
std::string drop_last_fields(const std::string& text, int n) {
  std::stringstream in(text);
  std::string out;
  for (std::string line; std::getline(in, line);) {
    for (int i = 0; i < n && line.rfind(',') != std::string::npos; ++i) line.erase(line.rfind(','));
    out += line + "\n";
  }
  return out;
}

// cv_summary.md without the training-minutes column (the last cell of each fold row).
std::string without_minutes(const std::string& summary) {
  return std::regex_replace(summary, std::regex(R"(\| [0-9]+\.[0-9] \|\n)"), "| - |\n");
}

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = 0; (at = text.find(what, at)) != std::string::npos; at += what.size()) ++n;
  return n;
}

// Lines of train.log that start a run ("run DIR: ...") and that resume one.
void expect_trained_once(const fs::path& run) {
  const std::string log = slurp(run / "train.log");
  EXPECT_EQ(count("\n" + log, "\nrun "), 1u) << run << "\n" << log;
  EXPECT_EQ(count(log, "resumed from"), 0u) << run << "\n" << log;
}

// The joblog GNU parallel wrote: for each job, the last word of its command -> its exit value.
std::map<std::string, std::vector<std::string>> joblog(const fs::path& file) {
  std::stringstream in(slurp(file));
  std::map<std::string, std::vector<std::string>> jobs;
  std::string line;
  std::getline(in, line);  // Seq Host Starttime JobRuntime Send Receive Exitval Signal Command
  while (std::getline(in, line)) {
    std::vector<std::string> cols;
    std::stringstream fields(line);
    for (std::string c; std::getline(fields, c, '\t');) cols.push_back(c);
    if (cols.size() < 9) continue;
    const std::string& cmd = cols[8];
    const size_t at = cmd.find(" --cell "), fold = cmd.find(" --fold ");
    std::string key = at != std::string::npos ? cmd.substr(at + 8) : fold != std::string::npos ? cmd.substr(fold + 8) : cmd;
    key = key.substr(0, key.find(' '));
    jobs[key].push_back(cols[6]);
  }
  return jobs;
}

// The same cells, trained the same way: the report (wall minutes aside) and every cell's losses.
void expect_same_sweep(const fs::path& serial, const fs::path& other) {
  EXPECT_EQ(drop_last_fields(slurp(other / "sweep.csv"), 1), drop_last_fields(slurp(serial / "sweep.csv"), 1));
  for (const auto& cell : kCells) {
    SCOPED_TRACE(cell);
    expect_trained_once(other / "cells" / cell);
    EXPECT_EQ(drop_last_fields(slurp(other / "cells" / cell / "metrics.csv"), 2),
              drop_last_fields(slurp(serial / "cells" / cell / "metrics.csv"), 2));
    EXPECT_FALSE(slurp(other / "cells" / cell / "test_eval.json").empty());
  }
  for (const char* k : {"k1", "k2"}) expect_trained_once(other / "vqvae" / k);
}

// Synthetic scenes and the two sweep configs.
struct SweepSpace {
  Scratch s;
  fs::path vq_cfg, cell_cfg;
  explicit SweepSpace(const std::string& tag) : s(tag) {
    const fs::path data = s.dir / "data";
    EXPECT_EQ(run_grasp(s, "synth --out " + data.string() + " --n 12 --seed 5").code, 0);
    vq_cfg = s.dir / "vqvae.yaml";
    cell_cfg = s.dir / "cell.yaml";
    std::ofstream(vq_cfg) << grasp::testing::with_data(grasp::testing::kTinySweepVqvae, data.string());
    std::ofstream(cell_cfg) << grasp::testing::with_data(grasp::testing::kTinySweepCell, data.string());
  }
  // scripts/sweep_splits.sh CELL_CONFIG OUT --folds 2 --fractions 0.5,1 --vqvae-config VQ OPTIONS
  CliRun sweep(const fs::path& out, const std::string& options, const std::string& env = "") const {
    return run_script(s, "sweep_splits.sh",
                      cell_cfg.string() + " " + out.string() + " --folds 2 --fractions 0.5,1 --vqvae-config " + vq_cfg.string() +
                          " " + options,
                      env);
  }
};

bool gnu_parallel_installed() { return std::system("command -v parallel > /dev/null 2>&1") == 0; }

}  // namespace

TEST(ParallelSweeps, SweepThroughGnuParallelOnTwoLocalHostsRunsEveryCellOnceAndMatchesSerial) {
  ASSERT_TRUE(gnu_parallel_installed()) << "GNU parallel missing (scripts/setup.sh installs it)";
  const SweepSpace w("parallel_sweep");
  const fs::path serial = w.s.dir / "serial", par = w.s.dir / "par", hosts = w.s.dir / "hosts";
  const CliRun one = w.sweep(serial, "--jobs 1");
  ASSERT_EQ(one.code, 0) << one.out << one.err;

  // ':' twice: GNU parallel 20221122 merges the two into one local sshlogin, J (2) jobs on it.
  std::ofstream(hosts) << ":\n:\n";
  const CliRun many = w.sweep(par, "--jobs 2 --sshloginfile " + hosts.string(), "VQ_THREADS=1");
  ASSERT_EQ(many.code, 0) << many.out << many.err;
  for (const auto& cell : kCells) EXPECT_EQ(count(many.out, "sweep_splits: " + cell + "\n"), 1u) << cell << many.out;
  // Each fold's VQ-VAE once, by the first of its RGI-NNet cells (the other waits on the lock).
  for (const char* k : {"k1", "k2"}) EXPECT_EQ(count(many.out, std::string("sweep_splits: vqvae/") + k + "\n"), 1u) << many.out;
  const auto jobs = joblog(par / "parallel_joblog.tsv");
  EXPECT_EQ(jobs.size(), kCells.size());
  for (const auto& cell : kCells) EXPECT_EQ(jobs.count(cell) ? jobs.at(cell) : std::vector<std::string>{},
                                            std::vector<std::string>{"0"}) << cell;
  expect_same_sweep(serial, par);

  // Run again: every cell is skipped, the report is the same.
  const std::string csv = slurp(par / "sweep.csv");
  const CliRun again = w.sweep(par, "--jobs 2 --sshloginfile " + hosts.string(), "VQ_THREADS=1");
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_EQ(count(again.out, "already done"), kCells.size()) << again.out;
  EXPECT_EQ(slurp(par / "sweep.csv"), csv);
}

TEST(ParallelSweeps, SlurmArrayScriptTrainsTheSameCellsTaskByTask) {
  const SweepSpace w("slurm_sweep");
  const fs::path serial = w.s.dir / "serial", out = w.s.dir / "slurm", batch = w.s.dir / "sweep.sbatch";
  const CliRun one = w.sweep(serial, "");
  ASSERT_EQ(one.code, 0) << one.out << one.err;

  const CliRun printed = w.sweep(out, "--slurm");
  ASSERT_EQ(printed.code, 0) << printed.out << printed.err;
  EXPECT_FALSE(fs::exists(out / "vqvae")) << "--slurm trains nothing";
  EXPECT_NE(printed.out.find("\n#SBATCH --array=0-11\n"), std::string::npos) << printed.out;
  std::ofstream(batch) << printed.out;
  // The submission lines: the array, then the report after it (--wrap '...').
  std::vector<std::string> wraps;
  const std::regex wrap("--wrap '([^']*)'");
  for (std::sregex_iterator it(printed.out.begin(), printed.out.end(), wrap), end; it != end; ++it)
    wraps.push_back((*it)[1]);
  ASSERT_EQ(wraps.size(), 1u) << printed.out;
  EXPECT_NE(wraps[0].find("sweep-report"), std::string::npos) << wraps[0];
  EXPECT_NE(printed.out.find("--dependency=afterok:$cells"), std::string::npos) << printed.out;

  // What Slurm would do: the array's tasks (an RGI-NNet task trains its fold's VQ-VAE first), then the report.
  for (size_t i = 0; i < kCells.size(); ++i) {
    const CliRun task = run_command(w.s, "SLURM_ARRAY_TASK_ID=" + std::to_string(i) + " bash " + batch.string());
    ASSERT_EQ(task.code, 0) << i << "\n" << task.out << task.err;
    EXPECT_NE(task.out.find("sweep_splits: " + kCells[i] + "\n"), std::string::npos) << i << task.out;
  }
  const CliRun report = run_command(w.s, wraps[0]);
  ASSERT_EQ(report.code, 0) << report.out << report.err;
  expect_same_sweep(serial, out);
}

TEST(ParallelSweeps, CrossValidationWithTwoJobsMatchesSerialAndItsSlurmScript) {
  ASSERT_TRUE(gnu_parallel_installed()) << "GNU parallel missing (scripts/setup.sh installs it)";
  const Scratch s("parallel_cv");
  const fs::path data = s.dir / "data", cfg = s.dir / "tiny.yaml";
  ASSERT_EQ(run_grasp(s, "synth --out " + data.string() + " --n 6 --seed 3").code, 0);
  std::ofstream(cfg) << "model: {arch: ginnet, channel_size: 4}\n"
                        "data: {root: '" << data.string() << "', dataset: synthetic, output_size: 64, val_fraction: 0.25}\n"
                        "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 1, threads: 1}\n";
  const auto cv = [&](const fs::path& out, const std::string& options) {
    return run_script(s, "cross_validate.sh", cfg.string() + " " + out.string() + " 3 " + options + " -- --quiet");
  };
  const fs::path serial = s.dir / "serial", par = s.dir / "par", out = s.dir / "slurm", batch = s.dir / "cv.sbatch";
  const CliRun one = cv(serial, "");
  ASSERT_EQ(one.code, 0) << one.out << one.err;
  ASSERT_NE(one.out.find("3 of 3 folds"), std::string::npos) << one.out;

  const CliRun two = cv(par, "--jobs 2");
  ASSERT_EQ(two.code, 0) << two.out << two.err;
  EXPECT_EQ(without_minutes(slurp(par / "cv_summary.md")), without_minutes(slurp(serial / "cv_summary.md")));
  const auto jobs = joblog(par / "parallel_joblog.tsv");
  EXPECT_EQ(jobs.size(), 3u);
  for (const char* k : {"1", "2", "3"}) {
    EXPECT_EQ(jobs.count(k) ? jobs.at(k) : std::vector<std::string>{}, std::vector<std::string>{"0"}) << k;
    EXPECT_EQ(count(two.out, std::string("fold ") + k + ":\tcross_validate: fold " + k + "/3 -> "), 1u) << two.out;
    expect_trained_once(par / (std::string("fold") + k));
  }

  // --slurm: an array of the 3 folds; each task by hand, then the summary job's command.
  const CliRun printed = cv(out, "--slurm");
  ASSERT_EQ(printed.code, 0) << printed.out << printed.err;
  EXPECT_NE(printed.out.find("\n#SBATCH --array=0-2\n"), std::string::npos) << printed.out;
  EXPECT_NE(printed.out.find("\n#SBATCH --cpus-per-task=1\n"), std::string::npos) << printed.out;
  std::ofstream(batch) << printed.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(printed.out, m, std::regex("--wrap '([^']*)'"))) << printed.out;
  const std::string summary_cmd = m[1];
  for (int i = 0; i < 3; ++i) {
    const CliRun task = run_command(s, "SLURM_ARRAY_TASK_ID=" + std::to_string(i) + " bash " + batch.string());
    ASSERT_EQ(task.code, 0) << i << "\n" << task.out << task.err;
    EXPECT_NE(task.out.find("cross_validate: fold " + std::to_string(i + 1) + "/3 -> "), std::string::npos) << task.out;
  }
  const CliRun summary = run_command(s, summary_cmd);
  ASSERT_EQ(summary.code, 0) << summary.out << summary.err;
  EXPECT_EQ(count(summary.out, "already done"), 3u) << summary.out;
  EXPECT_EQ(without_minutes(slurp(out / "cv_summary.md")), without_minutes(slurp(serial / "cv_summary.md")));
}

TEST(ParallelSweeps, BadHostFileCellAndFoldFailNamingThem) {
  const SweepSpace w("parallel_bad");
  const CliRun hosts = w.sweep(w.s.dir / "out", "--jobs 2 --sshloginfile " + (w.s.dir / "nope").string());
  EXPECT_EQ(hosts.code, 1);
  EXPECT_NE(hosts.err.find("sweep_splits: sshloginfile " + (w.s.dir / "nope").string() + " not found"), std::string::npos)
      << hosts.err;
  const CliRun cell = w.sweep(w.s.dir / "out", "--cell k1_f0.5_bogus_s1");
  EXPECT_EQ(cell.code, 1);
  EXPECT_NE(cell.err.find("sweep_splits: unknown cell 'k1_f0.5_bogus_s1'"), std::string::npos) << cell.err;
  const CliRun both = w.sweep(w.s.dir / "out", "--slurm --sshloginfile " + w.vq_cfg.string());
  EXPECT_EQ(both.code, 1);
  EXPECT_NE(both.err.find("--slurm and --sshloginfile exclude each other"), std::string::npos) << both.err;
  const CliRun cv = run_script(w.s, "cross_validate.sh", w.cell_cfg.string() + " " + (w.s.dir / "cv").string() + " 3 --fold 4");
  EXPECT_EQ(cv.code, 1);
  EXPECT_NE(cv.err.find("cross_validate: --fold expects a fold in 1..3, got '4'"), std::string::npos) << cv.err;
}
