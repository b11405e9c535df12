// `grasp synth`: renders synthetic RGB-D table-top scenes with grasp rectangles in the Cornell layout.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "cli/command.h"
#include "cli/progress_line.h"
#include "common/check.h"
#include "data/synth_scene.h"
#include "data/synth_writer.h"
#include "eval/visualize.h"

namespace {

struct Args {
  std::string out;
  int n = 10;
  uint64_t seed = 1;
  std::string folder = "01";
  int first_id = 100;
  std::string preview;
  grasp::data::SynthOptions options;
};

int run(const Args& a) {
  namespace fs = std::filesystem;
  GRASP_CHECK(a.n >= 1, "synth: expected --n >= 1, got ", a.n);
  GRASP_CHECK(a.first_id >= 0 && a.first_id + a.n - 1 <= 9999, "synth: ids ", a.first_id, "..", a.first_id + a.n - 1,
              " do not fit 4 digits");
  GRASP_CHECK(!a.folder.empty() && a.folder.find('/') == std::string::npos, "synth: expected a folder name like 01, got \"",
              a.folder, "\"");
  const fs::path dir = fs::path(a.out) / a.folder;
  if (!a.preview.empty()) fs::create_directories(a.preview);
  size_t positives = 0, negatives = 0, objects = 0;
  const auto t0 = std::chrono::steady_clock::now();
  grasp::cli::ProgressLine progress;
  for (int k = 0; k < a.n; ++k) {
    const auto sample = grasp::data::generate_synth_sample(a.seed, k, a.options);
    const int id = a.first_id + k;
    grasp::data::write_cornell_sample(dir, id, sample);
    if (!a.preview.empty()) {
      char name[32];
      std::snprintf(name, sizeof name, "pcd%04dpreview.png", id);
      cv::Mat preview = sample.render.bgr.clone();
      grasp::eval::draw_labels(preview, sample.positive, sample.negative);
      cv::imwrite((fs::path(a.preview) / name).string(), preview);
    }
    positives += sample.positive.size();
    negatives += sample.negative.size();
    objects += sample.scene.objects.size();
    progress.show("[%d/%d] pcd%04d: %zu objects, %zu positive, %zu negative grasps", k + 1, a.n, id,
                 sample.scene.objects.size(), sample.positive.size(), sample.negative.size());
  }
  progress.finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("synth: %d images in %s (ids %04d..%04d, seed %llu): %zu objects, %zu positive, %zu negative grasps, %.2f s/image\n",
              a.n, dir.c_str(), a.first_id, a.first_id + a.n - 1, static_cast<unsigned long long>(a.seed), objects,
              positives, negatives, seconds / a.n);
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"synth", "Render synthetic RGB-D table-top scenes with grasp rectangles in the Cornell layout", [](CLI::App& sub) {
       auto a = std::make_shared<Args>();
       sub.add_option("--out", a->out, "Output root; files go to OUT/FOLDER/pcdNNNN*")->required();
       sub.add_option("--n", a->n, "Number of images");
       sub.add_option("--seed", a->seed, "Seed (the same seed gives the same files)");
       sub.add_option("--folder", a->folder, "Cornell folder name");
       sub.add_option("--first-id", a->first_id, "Id of the first image (Cornell starts at 0100)");
       sub.add_option("--preview", a->preview,
                      "Also write pcdNNNNpreview.png into this folder: positives green, negatives red, jaw edges thick");
       sub.add_option("--min-objects", a->options.min_objects, "Fewest objects per scene");
       sub.add_option("--max-objects", a->options.max_objects, "Most objects per scene");
       return [a] { return run(*a); };
     }});

}  // namespace
