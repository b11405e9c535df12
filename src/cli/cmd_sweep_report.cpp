// `grasp sweep-report OUT|OUT/cells [--out DIR]`: sweep.{md,csv,png} and verdict.md from the finished cells.
#include <cstdio>

#include "cli/command.h"
#include "common/check.h"
#include "eval/sweep_report.h"

namespace {

const bool registered = grasp::cli::register_command(
    {"sweep-report", "Tables, paired tests, verdict and plot of a split-ratio sweep (scripts/sweep_splits.sh OUT)",
     [](CLI::App& sub) {
       auto in = std::make_shared<std::string>();
       auto out = std::make_shared<std::string>();
       sub.add_option("sweep", *in, "The sweep folder (the OUT of scripts/sweep_splits.sh) or its cells/ folder")->required();
       sub.add_option("--out", *out, "Where to write the report (default: the sweep folder)");
       return [in, out] {
         const auto sweep = grasp::eval::read_sweep(*in);
         GRASP_CHECK(!sweep.cells.empty(), "sweep-report: no finished cell under ", (sweep.out / "cells").string(),
                     " (a cell is finished when its folder has test_eval.json)");
         const auto report = grasp::eval::write_sweep_report(sweep, out->empty() ? sweep.out : std::filesystem::path(*out));
         std::fputs(report.markdown.c_str(), stdout);
         for (const auto& p : report.written) std::fprintf(stderr, "sweep-report: wrote %s\n", p.string().c_str());
         return 0;
       };
     }});

}  // namespace
