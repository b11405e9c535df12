// `grasp depth-fill-eval`: RMSE (mm) and time per image of the depth fillers on hidden valid pixels.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/command.h"
#include "cli/progress_line.h"
#include "common/check.h"
#include "data/depth_fill_eval.h"

namespace {

using grasp::data::DepthFiller;

struct Args {
  std::string data;
  int n = 0;
  int skip = 0;
  uint64_t seed = 7;
  std::string json;
  std::vector<std::string> fillers{"inpaint", "colorization"};
  std::string energy = "laplacian";
  grasp::data::ColorizationOptions colorization;
  grasp::data::HoleOptions holes;
};

int run(const Args& a) {
  auto files = grasp::data::find_depth_files(a.data);
  GRASP_CHECK(!files.empty(), "depth-fill-eval: no pcd*d.tiff files in ", a.data);
  GRASP_CHECK(a.skip >= 0 && a.skip < static_cast<int>(files.size()), "depth-fill-eval: --skip ", a.skip,
              " leaves no images of ", files.size());
  files.erase(files.begin(), files.begin() + a.skip);
  if (a.n > 0 && a.n < static_cast<int>(files.size())) files.resize(a.n);
  grasp::data::ColorizationOptions copt = a.colorization;
  copt.energy = grasp::data::parse_colorization_energy(a.energy);

  nlohmann::json report;
  report["images"] = files.size();
  report["seed"] = a.seed;
  report["holes"] = {{"random_fraction", a.holes.random_fraction}, {"blobs", a.holes.blobs},
                     {"min_radius", a.holes.min_radius}, {"max_radius", a.holes.max_radius}, {"border", a.holes.border}};
  report["colorization"] = {{"energy", a.energy}, {"variance_scale", copt.variance_scale},
                            {"min_variance", copt.min_variance}, {"weight_floor", copt.weight_floor},
                            {"radius", copt.radius}};
  std::printf("Depth fill on %zu images (%s .. %s), seed %llu: %.0f %% random + %d blobs hidden\n\n", files.size(),
              files.front().filename().c_str(), files.back().filename().c_str(),
              static_cast<unsigned long long>(a.seed), 100 * a.holes.random_fraction, a.holes.blobs);
  std::printf("| filler | images | RMSE mm (mean over images) | RMSE mm (all hidden pixels) | hidden px / image | time / image (s) |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const auto& name : a.fillers) {
    const DepthFiller filler = grasp::data::parse_depth_filler(name);
    double sum_rmse = 0, sum_sq = 0, sum_time = 0;
    long sum_hidden = 0;
    grasp::cli::ProgressLine progress;
    nlohmann::json rows = nlohmann::json::array();
    for (size_t k = 0; k < files.size(); ++k) {
      const auto row = grasp::data::evaluate_fill(files[k], filler, a.seed, a.holes, copt);
      sum_rmse += row.rmse_mm;
      sum_sq += row.rmse_mm * row.rmse_mm * row.hidden;
      sum_hidden += row.hidden;
      sum_time += row.seconds;
      rows.push_back({{"id", row.id}, {"hidden", row.hidden}, {"rmse_mm", row.rmse_mm}, {"seconds", row.seconds}});
      progress.show("%s %zu/%zu %s rmse %.2f mm %.3f s", name.c_str(), k + 1, files.size(), row.id.c_str(), row.rmse_mm,
                    row.seconds);
    }
    progress.finish();
    const double n = static_cast<double>(files.size());
    std::printf("| %s | %zu | %.3f | %.3f | %.0f | %.3f |\n", name.c_str(), files.size(), sum_rmse / n,
                std::sqrt(sum_sq / sum_hidden), sum_hidden / n, sum_time / n);
    std::fflush(stdout);
    report["fillers"][name] = {{"rmse_mm_mean", sum_rmse / n}, {"rmse_mm_pooled", std::sqrt(sum_sq / sum_hidden)},
                               {"seconds_per_image", sum_time / n}, {"per_image", rows}};
  }
  if (!a.json.empty()) {
    std::ofstream out(a.json);
    GRASP_RUNTIME_CHECK(out, "depth-fill-eval: cannot write ", a.json);
    out << report.dump(2) << "\n";
  }
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"depth-fill-eval", "Score the depth fillers (RMSE on hidden valid pixels, time per image)", [](CLI::App& sub) {
       auto a = std::make_shared<Args>();
       sub.add_option("--data", a->data, "Folder with pcdNNNNd.tiff and pcdNNNNr.png (or its parent)")->required();
       sub.add_option("--n", a->n, "Use the first N images (0 = all)");
       sub.add_option("--skip", a->skip, "Skip the first K sorted images");
       sub.add_option("--seed", a->seed, "Seed of the hidden-pixel pattern");
       sub.add_option("--json", a->json, "Write per-image results to this JSON file");
       sub.add_option("--fillers", a->fillers, "Fillers to score (inpaint, colorization)");
       sub.add_option("--energy", a->energy, "Colorization energy: levin | levin-unknown | laplacian");
       sub.add_option("--variance-scale", a->colorization.variance_scale, "Colorization: affinity variance scale");
       sub.add_option("--min-variance", a->colorization.min_variance, "Colorization: affinity variance floor");
       sub.add_option("--weight-floor", a->colorization.weight_floor, "Colorization: weight added to every affinity");
       sub.add_option("--radius", a->colorization.radius, "Colorization: window radius (1 = 3x3)");
       sub.add_option("--random-fraction", a->holes.random_fraction, "Fraction of valid pixels hidden at random");
       sub.add_option("--blobs", a->holes.blobs, "Number of hidden elliptic blobs");
       sub.add_option("--max-radius", a->holes.max_radius, "Largest blob semi-axis (px)");
       sub.add_option("--border", a->holes.border, "Never hide pixels closer than this to the border");
       return [a] { return run(*a); };
     }});

}  // namespace
