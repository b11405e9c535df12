// `grasp suggest`: which unlabelled images of a folder to label next — ranked by the model's uncertainty
// (its best grasp disagrees across views it was trained to answer alike) with a diversity term; docs/labelling.md.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "cli/progress_line.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "common/suggest.h"
#include "label/image_folder.h"
#include "label/suggest_run.h"

namespace fs = std::filesystem;

namespace grasp::cli {
namespace {

struct SuggestArgs {
  ModelArgs model;
  DetectArgs detect;
  std::string data, json;
  int n = 10;
  double diversity = 1.0;
  unsigned seed = 1;
};

int run_suggest(SuggestArgs a) {
  GRASP_CHECK(fs::is_directory(a.data), "--data: expected a folder of Cornell-layout images, got '", a.data, "'",
              did_you_mean_path(a.data));
  GRASP_CHECK(a.n >= 1, "--n: expected at least 1 image, got ", a.n);
  GRASP_CHECK(a.diversity >= 0, "--diversity: expected a weight >= 0, got ", a.diversity);
  label::SuggestOptions options;
  options.frame = a.detect.frame_options();
  options.n = static_cast<size_t>(a.n);
  options.diversity = a.diversity;
  options.seed = a.seed;
  const label::ImageFolder folder(a.data);
  const auto model = a.model.load();
  options.views = label::views_of_checkpoint(a.model.checkpoint);
  std::string views;
  for (const auto& v : options.views) views += (views.empty() ? "" : ", ") + label::to_string(v);
  label::SuggestResult result;
  {
    ProgressLine line;
    result = label::suggest_next_images(*model, folder, options, [&](size_t done, size_t total) {
      line.show("suggest: %zu/%zu unlabelled images, %zu views each", done, total, options.views.size());
    });
  }
  std::printf("suggest: the %zu of %zu unlabelled images to label next (%zu labelled; uncertainty = disagreement of the "
              "best grasp over the views %s, from the model's training augmentation; minus %.3g x similarity)\n",
              result.ranked.size(), result.unlabelled, result.labelled, views.c_str(), a.diversity);
  std::printf("%4s  %-16s %7s %11s %10s  %s\n", "rank", "image", "score", "uncertainty", "similarity", "similar to");
  for (size_t k = 0; k < result.ranked.size(); ++k) {
    const label::RankedImage& r = result.ranked[k];
    std::printf("%4zu  %-16s %7.3f %11.3f %10.3f  %s\n", k + 1, r.id.c_str(), r.score, r.uncertainty, r.similarity,
                r.similar_to.empty() ? "-" : r.similar_to.c_str());
  }
  if (!a.json.empty()) {
    const std::string text = label::to_json(result, options).dump(2) + "\n";
    write_file_atomic(a.json, text.data(), text.size());
  }
  return 0;
}

const bool registered = register_command(
    {"suggest", "Rank a folder's unlabelled images by how uncertain the model is on them (which to label next)",
     [](CLI::App& sub) {
       auto a = std::make_shared<SuggestArgs>();
       a->detect.crop = "tiles";
       a->model.add_to(sub);
       sub.add_option("--data", a->data, "Cornell-layout folder: images without pcdNNNNcpos.txt are the candidates")
           ->required();
       sub.add_option("--n", a->n, "How many images to suggest")->capture_default_str();
       sub.add_option("--json", a->json, "Write the ranked list here (grasp label --order reads it)");
       sub.add_option("--seed", a->seed, "Seed of the tie order (the ranking is deterministic for a seed)")
           ->capture_default_str();
       sub.add_option("--diversity", a->diversity,
                      "Weight of the similarity to labelled / already chosen images (0: uncertainty alone)")
           ->capture_default_str();
       a->detect.add_to(sub, /*with_top_k=*/false);
       return [a] { return run_suggest(*a); };
     }});

}  // namespace
}  // namespace grasp::cli
