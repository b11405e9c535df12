// `grasp train CONFIG.yaml [--set key=value]... [--out RUN_DIR] [--resume RUN_DIR] [--print-config]`.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <ctime>

#include "cli/command.h"
#include "common/check.h"
#include "train/config.h"
#include "train/process_group.h"
#include "train/trainer.h"

namespace {

std::atomic<bool> stop_requested{false};
// Under mpirun: the line a signalled rank prints at once (prepared before training: a signal
// handler may only write). The launcher SIGTERMs the ranks left when one dies, and a rank blocked
// in a collective with the dead one never reaches the loop's own "interrupted" line.
std::string signal_line[2];  // SIGINT, SIGTERM
extern "C" void on_signal(int sig) {
  const std::string& line = signal_line[sig == SIGTERM ? 1 : 0];
  if (!stop_requested.exchange(true) && !line.empty()) {
    const ssize_t written = ::write(2, line.data(), line.size());
    (void)written;
  }
}

struct TrainArgs {
  std::string config;
  std::vector<std::string> sets;
  std::string out, resume;
  bool quiet = false;
  bool print_config = false;
  std::string print_config_for;  // a folder: print the config as a file there must say its paths
};

std::string default_run_dir(const std::string& config) {
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::localtime(&now));
  return "runs/" + std::filesystem::path(config).stem().string() + "-" + stamp;
}

int train_here(const TrainArgs& a) {
  using namespace grasp;
  std::filesystem::path run_dir = !a.resume.empty() ? a.resume : (!a.out.empty() ? a.out : default_run_dir(a.config));
  std::string config_path = a.config;
  if (config_path.empty()) {
    GRASP_CHECK(!a.resume.empty(), "train: give a CONFIG.yaml (or --resume RUN_DIR)");
    config_path = (run_dir / "config.yaml").string();
  }
  const train::TrainConfig cfg = train::load_config(config_path, a.sets);
  if (a.print_config) {
    std::fputs(train::to_yaml(cfg).c_str(), stdout);
    return 0;
  }
  if (!a.print_config_for.empty()) {
    std::fputs(train::to_yaml(cfg, a.print_config_for).c_str(), stdout);
    return 0;
  }
  const train::ProcessGroup& group = train::ProcessGroup::world();
  if (group.distributed())
    for (int k = 0; k < 2; ++k)
      signal_line[k] = str_cat("grasp: rank ", group.rank(), " of ", group.size(), ": ", k ? "SIGTERM" : "SIGINT",
                               ": stopping at the next step (if a rank has died, the launcher ends this one: the last "
                               "checkpoint, ", (run_dir / "checkpoints" / "last.safetensors").string(),
                               ", is whole; --resume ", run_dir.string(), " continues)\n");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  train::RunOptions o;
  o.run_dir = run_dir;
  o.resume = !a.resume.empty();
  train::TerminalProgress terminal(!a.quiet);
  o.observer = &terminal;
  o.stop = &stop_requested;
  const train::RunSummary s = train::run_training(cfg, o);
  if (s.interrupted) return grasp::kExitInterrupted;  // 130: the state is saved, --resume continues
  if (s.already_finished) return 0;                     // said on stderr; the run's files are as they were
  if (train::ProcessGroup::world().rank() != 0) return 0;  // rank 0 reports for a data-parallel run
  char selection[128] = "no validation images: the last epoch is kept as best";
  if (s.validated && s.best_values.count("val_accuracy"))
    std::snprintf(selection, sizeof selection, "best epoch %d (validation accuracy %.2f%%)", s.best_epoch + 1,
                  100.0 * s.best_values.at("val_accuracy"));
  else if (s.validated && s.best_values.count("val_psnr"))
    std::snprintf(selection, sizeof selection, "best epoch %d (validation PSNR %.2f dB)", s.best_epoch + 1,
                  s.best_values.at("val_psnr"));
  std::printf("run: %s\nepochs: %d%s, %s\n", run_dir.c_str(), s.epochs_done, s.early_stopped ? " (early stop)" : "",
              selection);
  if (!s.test_table.empty()) std::printf("\n%s", s.test_table.c_str());
  return 0;
}

// Under mpirun every rank trains; an error on any rank ends them all (MPI_Abort) with one line.
int run_train(const TrainArgs& a) {
  using namespace grasp;
  train::ProcessGroup& group = train::ProcessGroup::world();  // MPI_Init when mpirun started us
  if (!group.distributed()) return train_here(a);
  try {
    return train_here(a);
  } catch (const RuntimeFailure& e) {
    group.abort(str_cat("grasp: error: ", e.what()), kExitRuntime);
  } catch (const Error& e) {
    group.abort(str_cat("grasp: error: ", e.what()), kExitBadInput);
  } catch (const std::exception& e) {
    group.abort(str_cat("grasp: error: ", e.what()), kExitRuntime);
  }
}

const bool registered = grasp::cli::register_command(
    {"train", "Train a grasp network, an RGI-NNet or a VQ-VAE from a YAML configuration (checkpoints, resume, metrics, curves)",
     [](CLI::App& sub) {
       auto a = std::make_shared<TrainArgs>();
       sub.add_option("config", a->config, "Configuration file (YAML); optional with --resume");
       sub.add_option("--set", a->sets, "Override one key, e.g. --set train.epochs=1 (repeatable)");
       sub.add_option("--out", a->out, "Run directory (default runs/<config>-<time>)");
       sub.add_option("--resume", a->resume, "Continue the run in this directory from checkpoints/last");
       sub.add_flag("--quiet", a->quiet, "No progress bar");
       sub.add_flag("--print-config", a->print_config,
                    "Print the resolved configuration (every key, --set applied) and exit without training");
       sub.add_option("--print-config-for", a->print_config_for,
                      "As --print-config, with the paths as a config file in this folder must say them (relative to "
                      "it, the shared folder as ${GRASP_SHARED_DIR}): to copy a run's config.yaml elsewhere");
       return [a] { return run_train(*a); };
     }});

}  // namespace
