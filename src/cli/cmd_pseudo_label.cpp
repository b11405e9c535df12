// `grasp pseudo-label`: a trained model's confident grasps on a folder's images, written as a
// Cornell-layout folder (pseudo-label rectangles beside hard links to the images) to inspect with
// `grasp data-info --vis`, correct in `grasp label`, and train on.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "common/suggest.h"
#include "data/open_dataset.h"
#include "data/rect_io.h"
#include "data/split.h"
#include "eval/pseudo_label.h"

namespace fs = std::filesystem;

namespace grasp::cli {
namespace {

struct PseudoLabelArgs {
  ModelArgs model;
  DetectArgs detect;
  std::string data, dataset = "auto", split = "all", out;
};

// The image beside its pseudo-labels: a hard link (no copy; a copy across file systems), a file of the
// folder itself, so that grasp label, which follows no link out of its folder, can open it to correct them.
void place_image(const fs::path& src, const fs::path& dst) {
  std::error_code ec;
  fs::create_hard_link(src, dst, ec);
  if (!ec) return;
  fs::copy_file(src, dst, ec);
  GRASP_RUNTIME_CHECK(!ec, "pseudo-label: cannot write ", dst.string(), ": ", ec.message());
}

int run_pseudo_label(PseudoLabelArgs a) {
  GRASP_CHECK(fs::is_directory(a.data), "--data: expected a dataset folder, got '", a.data, "'", did_you_mean_path(a.data));
  GRASP_CHECK(a.detect.threshold > 0 && a.detect.threshold < 1, "--threshold: expected a quality in (0, 1), got ",
              a.detect.threshold);
  std::error_code ec;
  GRASP_CHECK(!fs::exists(a.out, ec) || (fs::is_directory(a.out, ec) && fs::is_empty(a.out, ec)), "--out: ", a.out,
              " exists and is not an empty folder (pseudo-labels are never written over labels that may have been "
              "corrected by hand)");
  const app::FrameOptions frame = a.detect.frame_options();
  eval::PseudoLabelOptions options;
  options.framing = frame.framing;
  options.detect = frame.eval;

  const auto model = a.model.load();
  data::DatasetSpec spec;
  spec.root = a.data;
  spec.kind = a.dataset;
  spec.min_valid_depth = model->config.input_channels == 3 ? 0.0 : a.detect.min_valid_depth;
  const auto dataset = data::open_dataset(spec);
  GRASP_CHECK(dataset->name() != "jacquard", "--data: pseudo-labels are written in the Cornell layout; ", a.data,
              " is a Jacquard dataset");
  const auto ids = dataset->ids();
  const data::Split split = data::make_split(ids, a.split);
  const std::vector<size_t>& images = a.split == "all" ? split.train : split.test;

  size_t written = 0, rects = 0, none = 0;
  for (size_t k = 0; k < images.size(); ++k) {
    const size_t i = images[k];
    const auto decoded = dataset->images(i);
    const cv::Mat depth = model->config.input_channels == 3 ? cv::Mat() : decoded->depth;
    const std::vector<GraspRect> found = eval::pseudo_label_image(*model, decoded->rgb, depth, options);
    std::fprintf(stderr, "\rpseudo-label: %zu/%zu images", k + 1, images.size());
    if (found.empty()) {
      ++none;
      continue;
    }
    const data::DatasetEntry& e = dataset->entry(i);
    const fs::path folder = fs::path(a.out) / e.rgb.parent_path().filename();
    fs::create_directories(folder);
    const std::string text = data::format_cornell_rects(found);
    write_file_atomic(folder / (e.id + "cpos.txt"), text.data(), text.size());
    write_file_atomic(folder / (e.id + "cneg.txt"), "", 0);  // no negatives: nothing was said to be wrong
    for (const fs::path& src : {e.rgb, e.depth}) place_image(src, folder / src.filename());
    ++written;
    rects += found.size();
  }
  std::fprintf(stderr, "\n");
  std::printf("pseudo-label: %zu of %zu images have a grasp above %.3g (%zu rectangles, at most %d per image) in %s; "
              "%zu have none and are left out\n",
              written, images.size(), a.detect.threshold, rects, a.detect.top_k, a.out.c_str(), none);
  std::printf("pseudo-label: check them with grasp data-info --data %s --vis sheet.jpg, correct them with grasp label --data %s\n",
              a.out.c_str(), a.out.c_str());
  return 0;
}

const bool registered = register_command(
    {"pseudo-label",
     "Write a model's confident grasps on a folder's images as Cornell labels (to inspect, correct and train on)",
     [](CLI::App& sub) {
       auto a = std::make_shared<PseudoLabelArgs>();
       a->detect.threshold = 0.5;
       a->detect.top_k = 3;
       a->model.add_to(sub);
       sub.add_option("--data", a->data, "Dataset folder (Cornell layout) whose images get pseudo-labels")->required();
       sub.add_option("--dataset", a->dataset, "auto | cornell")->capture_default_str();
       sub.add_option("--split", a->split, "Which images: all, or the test side of a split spec (ids:FILE, fold:K/N, ...)")
           ->capture_default_str();
       sub.add_option("--out", a->out, "New folder: the pseudo-labels (pcdNNNNcpos.txt) beside hard links to (or copies of) the images")->required();
       a->detect.add_to(sub);
       return [a] { return run_pseudo_label(*a); };
     }});

}  // namespace
}  // namespace grasp::cli
