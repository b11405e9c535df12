// `grasp sweep-report OUT`: sweep.{md,csv,png} from the finished cells of scripts/sweep_splits.sh.
#include <cstdio>

#include "cli/command.h"
#include "common/check.h"
#include "eval/sweep_report.h"

namespace {

const bool registered = grasp::cli::register_command(
    {"sweep-report", "Table, CSV and plot of a split-ratio sweep (scripts/sweep_splits.sh OUT)",
     [](CLI::App& sub) {
       auto out = std::make_shared<std::string>();
       sub.add_option("out", *out, "The sweep folder (with cells/)")->required();
       return [out] {
         GRASP_CHECK(std::filesystem::is_directory(*out), "sweep-report: expected a sweep folder, got '", *out, "'");
         const auto cells = grasp::eval::read_sweep_cells(*out);
         GRASP_CHECK(!cells.empty(), "sweep-report: no finished cell under ", *out, "/cells (a cell is finished when it ",
                     "has test_eval.json)");
         std::fputs(grasp::eval::write_sweep_report(*out, cells).c_str(), stdout);
         return 0;
       };
     }});

}  // namespace
