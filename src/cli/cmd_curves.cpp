// `grasp curves RUN... --out F.png`: several training runs' curves in one picture, and a line per run.
#include <cstdio>

#include "cli/command.h"
#include "common/check.h"
#include "train/run_curves.h"

namespace {

const bool registered = grasp::cli::register_command(
    {"curves", "Draw several training runs' curves together (their metrics.csv) and summarise each run",
     [](CLI::App& sub) {
       struct Args {
         std::vector<std::string> runs, labels, metrics = {"loss", "val_loss", "val_accuracy"};
         std::string out;
       };
       auto a = std::make_shared<Args>();
       sub.add_option("runs", a->runs, "Run folders (or their metrics.csv)")->required();
       sub.add_option("--out", a->out, "PNG to write")->required();
       sub.add_option("--label", a->labels, "Legend text per run, in order (default: the folder names)");
       sub.add_option("--metrics", a->metrics, "Comma-separated metrics.csv columns, one panel each")
           ->delimiter(',')
           ->capture_default_str();
       return [a] {
         GRASP_CHECK(a->labels.empty() || a->labels.size() == a->runs.size(), "curves: got ", a->labels.size(),
                     " --label for ", a->runs.size(), " runs");
         std::vector<grasp::train::RunMetrics> runs;
         for (size_t i = 0; i < a->runs.size(); ++i)
           runs.push_back(grasp::train::read_metrics_csv(a->runs[i], a->labels.empty() ? "" : a->labels[i]));
         grasp::train::draw_run_comparison(runs, a->metrics, a->out);
         std::printf("| run | epochs | final loss | highest val_accuracy (first epoch) | training minutes |\n|---|---:|---:|---|---:|\n");
         for (const auto& r : runs) {
           double best = -1, minutes = 0;
           int best_epoch = 0;
           for (const auto& m : r.epochs) {
             minutes += m.seconds / 60.0;
             if (m.has("val_accuracy") && m.get("val_accuracy") > best) best = m.get("val_accuracy"), best_epoch = m.epoch + 1;
           }
           const double loss = r.epochs.back().get("loss");
           char best_text[48] = "-";
           if (best >= 0) std::snprintf(best_text, sizeof best_text, "%.3f (%d)", best, best_epoch);
           std::printf("| %s | %zu | %.4g | %s | %.1f |\n", r.label.c_str(), r.epochs.size(), loss, best_text, minutes);
         }
         std::printf("wrote %s\n", a->out.c_str());
         return 0;
       };
     }});

}  // namespace
