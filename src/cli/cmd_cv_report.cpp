// `grasp cv-report OUT --folds N`: cv_summary.md of scripts/cross_validate.sh from the folds' files.
#include <cstdio>

#include "cli/command.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "eval/cv_report.h"

namespace {

struct CvReportArgs {
  std::string out, config, options;
  int folds = 0, split_seed = 1;
};

const bool registered = grasp::cli::register_command(
    {"cv-report", "Summary of a cross-validation (scripts/cross_validate.sh OUT): folds, mean +- std, pooled with its interval",
     [](CLI::App& sub) {
       auto a = std::make_shared<CvReportArgs>();
       sub.add_option("out", a->out, "The cross-validation folder (with fold1/, fold2/, ...)")->required();
       sub.add_option("--folds", a->folds, "How many folds the run has")->required()->check(CLI::PositiveNumber);
       sub.add_option("--config", a->config, "The config the folds trained (for the title)");
       sub.add_option("--split-seed", a->split_seed, "The folds' split seed (for the title)")->capture_default_str();
       sub.add_option("--options", a->options, "The grasp train options beyond the fold's split (for the record)");
       return [a] {
         GRASP_CHECK(std::filesystem::is_directory(a->out), "cv-report: expected the folder of a cross-validation, got '",
                     a->out, "'");
         const auto folds = grasp::eval::read_cv_folds(a->out, a->folds);
         const std::string md = grasp::eval::cv_summary_markdown(folds, {a->config, a->folds, a->split_seed, a->options});
         const auto file = std::filesystem::path(a->out) / "cv_summary.md";
         grasp::write_file_atomic(file, md.data(), md.size());
         std::fputs(md.c_str(), stdout);
         std::fprintf(stderr, "cv-report: wrote %s\n", file.string().c_str());
         return 0;
       };
     }});

}  // namespace
