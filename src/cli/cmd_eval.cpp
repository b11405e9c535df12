// `grasp eval`: accuracy of one or more checkpoints on a dataset split (Markdown table, JSON, CSV, figures).
#include <cstdio>
#include <fstream>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>

#include "cli/command.h"
#include "cli/precision_option.h"
#include "cli/progress_line.h"
#include "common/check.h"
#include "data/open_dataset.h"
#include "data/split.h"
#include "eval/frame_eval.h"
#include "eval/eval_run.h"
#include "eval/visualize.h"
#include "nn/checkpoint.h"

namespace {

namespace fs = std::filesystem;
using namespace grasp;

struct EvalArgs {
  std::vector<std::string> checkpoints, archs;
  std::vector<int> channel_sizes, input_channels;
  std::string data, dataset = "auto", split = "all", json, csv, vis, sheet, frame;
  std::string precision = "fp32";
  int top_k = 1, min_distance = 20, batch_size = 8, crop_size = 224;
  double iou = 0.25, threshold = 0.2, min_valid_depth = data::kDefaultMinValidDepth, scale = 1.0;
  bool iou_sweep = false, smooth_angle = false;
};

// --frame MODE: each image framed as `grasp predict --crop MODE` frames it, scored on its labels in
// full-image pixels; a table row per checkpoint.
int eval_frames(const EvalArgs& a, const std::vector<std::shared_ptr<nn::GraspModel>>& models,
                const std::vector<std::string>& labels, const data::Dataset& dataset, const data::Split& split,
                const eval::EvalOptions& detect) {
  GRASP_CHECK(a.vis.empty() && a.sheet.empty() && a.csv.empty(), "--frame: --vis, --sheet and --csv are for the "
              "reference framing; with --frame use --json");
  eval::Framing framing_mode = eval::parse_framing(a.frame, a.crop_size, "--frame");
  GRASP_CHECK(a.scale > 0 && std::isfinite(a.scale), "--scale: expected a positive factor, got ", a.scale);
  framing_mode.scale = a.scale;
  const std::string framing =
      eval::to_string(framing_mode) + (a.scale != 1.0 ? str_cat(", resized by ", a.scale) : std::string());
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  std::printf("| checkpoint | dataset | split | framing | images | correct | accuracy |\n|---|---|---|---|---:|---:|---:|\n");
  for (size_t m = 0; m < models.size(); ++m) {
    const eval::FrameEvalResult r = eval::evaluate_frames(*models[m], dataset, split.test, framing_mode, detect, a.iou);
    const int n = static_cast<int>(r.images.size());
    std::printf("| %s | %s | %s | %s | %d | %d | %.2f %% |\n", labels[m].c_str(), dataset.name().c_str(),
                a.split.c_str(), framing.c_str(), n, r.correct(), 100.0 * r.correct() / std::max(n, 1));
    nlohmann::ordered_json per_image = nlohmann::ordered_json::array();
    for (const auto& im : r.images)
      per_image.push_back({{"id", im.id}, {"success", im.success}, {"max_iou", im.max_iou},
                           {"crop_top_left", {im.crop_top, im.crop_left}}});
    j.push_back({{"checkpoint", labels[m]}, {"framing", framing}, {"images", n}, {"correct", r.correct()},
                 {"per_image", per_image}});
  }
  if (!a.json.empty()) {
    std::ofstream out(a.json);
    out << j.dump(2) << "\n";
    GRASP_RUNTIME_CHECK(out.good(), "--json: cannot write ", a.json);
  }
  return 0;
}

// Opens --data as the named dataset, or guesses it from the layout ("auto").
std::unique_ptr<data::Dataset> open_dataset(const fs::path& root, const std::string& kind, double min_valid_depth) {
  data::DatasetSpec spec;
  spec.root = root;
  spec.kind = kind;
  spec.min_valid_depth = min_valid_depth;
  return data::open_dataset(spec);
}

// One line on stderr when images were changed while decoding (their per_image[].warnings say how).
void report_warnings(const eval::EvalResult& r, const std::string& json) {
  size_t images = 0;
  std::string first;
  for (const eval::ImageResult& i : r.per_image) {
    if (i.warnings.empty()) continue;
    if (images++ == 0) first = i.warnings.front();
  }
  if (images == 0) return;
  std::fprintf(stderr, "eval: warning: %zu of %zu images were changed while decoding (first: %s)%s\n", images,
               r.per_image.size(), first.c_str(),
               json.empty() ? "; --json lists them per image" : ("; see per_image[].warnings in " + json).c_str());
}

// The value of a per-checkpoint option for checkpoint m: none given, one for all, or one each.
template <typename T>
std::optional<T> per_checkpoint(const std::vector<T>& values, size_t m, size_t checkpoints, const char* flag) {
  GRASP_CHECK(values.size() <= 1 || values.size() == checkpoints, flag, ": expected once (for every checkpoint) or ",
              checkpoints, " times (one per --checkpoint), got ", values.size());
  if (values.empty()) return std::nullopt;
  return values.size() == 1 ? values.front() : values[m];
}

// A weights file's label: its name without ".safetensors" (a released PyTorch file such as
// "ginnet_epoch_06_iou_0.99" keeps its whole name: its ".99" is no extension).
std::string weights_label(const std::string& path) {
  const fs::path p(path);
  return p.extension() == ".safetensors" ? p.stem().string() : p.filename().string();
}

// Row labels: the weights file labels, or the paths as given when two labels coincide.
std::vector<std::string> row_labels(const std::vector<std::string>& checkpoints) {
  std::vector<std::string> labels;
  std::set<std::string> seen;
  bool clash = false;
  for (const auto& c : checkpoints) clash |= !seen.insert(weights_label(c)).second;
  for (const auto& c : checkpoints) labels.push_back(clash ? c : weights_label(c));
  return labels;
}

// --sheet FILE for one checkpoint; FILE's stem + "_" + label + its extension for each of several.
fs::path sheet_path(const fs::path& file, const std::string& label) {
  if (label.empty()) return file;
  return file.parent_path() / (file.stem().string() + "_" + label + file.extension().string());
}

// "bad/name" -> "bad_name": a label as a folder name.
std::string folder_name(std::string s) {
  for (char& ch : s)
    if (ch == '/' || ch == '\\' || ch == ':') ch = '_';
  return s;
}

int run_eval(const EvalArgs& a) {
  GRASP_CHECK(!a.checkpoints.empty(), "--checkpoint: expected at least one weights file, got none");
  for (const auto& c : a.checkpoints)
    GRASP_CHECK(fs::is_regular_file(c), "--checkpoint: expected an existing weights file, got '", c, "'");
  GRASP_CHECK(a.top_k >= 1, "--top-k: expected at least 1, got ", a.top_k);
  GRASP_CHECK(a.iou > 0 && a.iou < 1, "--iou: expected a threshold in (0, 1), got ", a.iou);
  GRASP_CHECK(a.batch_size >= 1, "--batch-size: expected at least 1, got ", a.batch_size);
  GRASP_CHECK(a.min_distance >= 1, "--min-distance: expected at least 1 pixel, got ", a.min_distance);
  GRASP_CHECK(a.min_valid_depth >= 0 && a.min_valid_depth <= 1, "--min-valid-depth: expected a fraction in [0, 1], got ",
              a.min_valid_depth);

  // Every model loads before the first image, so a wrong file or architecture fails at once.
  std::vector<std::shared_ptr<nn::GraspModel>> models;
  const size_t n = a.checkpoints.size();
  for (size_t m = 0; m < n; ++m) {
    nn::ModelOverrides o;
    o.arch = per_checkpoint(a.archs, m, n, "--arch");
    o.channel_size = per_checkpoint(a.channel_sizes, m, n, "--channel-size");
    o.input_channels = per_checkpoint(a.input_channels, m, n, "--input-channels");
    models.push_back(nn::load_model(a.checkpoints[m], o));
  }

  bool reads_depth = false;  // an RGB-only model (3 input channels) ignores the depth images
  for (const auto& m : models) reads_depth |= m->config.input_channels != 3;
  const auto dataset = open_dataset(a.data, a.dataset, reads_depth ? a.min_valid_depth : 0.0);
  if (!dataset->dropped_rects().empty())
    std::fprintf(stderr, "eval: warning: %zu ground-truth rectangles cannot be a grasp and were dropped (first: %s)\n",
                 dataset->dropped_rects().size(), dataset->dropped_rects().front().c_str());
  const data::Split split = data::make_split(dataset->ids(), a.split);
  GRASP_CHECK(!split.test.empty(), "--split ", a.split, ": expected at least one test image among ", dataset->size(),
              ", got none");

  eval::EvalRunOptions run;
  run.split = a.split;
  run.batch_size = a.batch_size;
  run.eval.detect.peaks.num_peaks = a.top_k;
  run.eval.detect.peaks.min_distance = a.min_distance;
  run.eval.detect.peaks.threshold_abs = a.threshold;
  run.eval.metric.iou_threshold = a.iou;
  run.eval.post.smooth_cos_sin = a.smooth_angle;

  const std::vector<std::string> labels = row_labels(a.checkpoints);
  GRASP_CHECK(!a.frame.empty() || (a.scale == 1.0 && a.crop_size == 224), "--scale and --crop-size: expected with --frame "
              "(the reference framing crops around the labels at the dataset's size)");
  if (!a.frame.empty()) return eval_frames(a, models, labels, *dataset, split, run.eval);
  std::vector<eval::EvalResult> results;
  for (size_t m = 0; m < models.size(); ++m) {
    run.label = labels[m];
    fs::path vis_dir;
    if (!a.vis.empty()) {
      vis_dir = models.size() == 1 ? fs::path(a.vis) : fs::path(a.vis) / folder_name(labels[m]);
      fs::create_directories(vis_dir);
    }
    std::fprintf(stderr, "eval: %s (%s, %d input channels) on %s %s: %zu images, batch %d (forward ms = batch time / size)\n",
                 labels[m].c_str(), models[m]->config.arch.c_str(), models[m]->config.input_channels,
                 dataset->name().c_str(), a.split.c_str(), split.test.size(), a.batch_size);
    eval::ContactSheet sheet;
    cli::ProgressLine progress;
    auto on_image = [&](const eval::EvalImageEvent& e) {
      progress.show("  image %zu/%zu %-12s %-7s IoU %.3f  correct %d/%zu (%.1f %%)", e.position, e.total,
                    e.sample.id.c_str(), e.result.success ? "success" : "miss", e.result.max_iou, e.correct_so_far,
                    e.position, 100.0 * e.correct_so_far / double(e.position));
      if (!vis_dir.empty()) {
        eval::PanelOptions panel;
        char title[160];
        std::snprintf(title, sizeof title, "%s  %s  IoU %.2f  %s", e.sample.id.c_str(),
                      e.result.success ? "success" : "miss", e.result.max_iou, labels[m].c_str());
        panel.title = title;
        eval::write_panel_png(vis_dir / (e.sample.id + ".png"), e.sample.rgb, e.sample.gt, e.result.grasps, e.maps,
                              panel);
      }
      if (!a.sheet.empty())
        sheet.add(e.sample.rgb, e.sample.gt, e.result.grasps, e.result.success, e.sample.id, e.result.max_iou);
    };
    results.push_back(eval::evaluate_model(*models[m], *dataset, split.test, run, on_image));
    if (m == 0) report_warnings(results.back(), a.json);  // the images are the same for every checkpoint
    if (!a.sheet.empty())
      eval::write_image(sheet_path(a.sheet, models.size() == 1 ? "" : folder_name(labels[m])),
                        sheet.render(labels[m] + " on " + dataset->name() + " " + a.split));
  }

  const std::vector<double> sweep = a.iou_sweep ? eval::default_iou_sweep() : std::vector<double>{};
  std::fputs(eval::markdown_table(results, sweep).c_str(), stdout);
  std::fflush(stdout);
  if (!a.json.empty()) eval::write_json(a.json, results);
  if (!a.csv.empty()) eval::write_csv(a.csv, results);
  if (!a.vis.empty()) std::fprintf(stderr, "eval: figures in %s\n", a.vis.c_str());
  if (!a.sheet.empty()) std::fprintf(stderr, "eval: contact sheet%s %s\n", models.size() == 1 ? "" : "s beside",
                                     a.sheet.c_str());
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"eval", "Accuracy of checkpoints on a dataset split: Markdown table (stdout), per-image JSON/CSV, figures",
     [](CLI::App& sub) {
       auto a = std::make_shared<EvalArgs>();
       sub.add_option("--checkpoint", a->checkpoints, "Model weights (safetensors, or a PyTorch file: torch.save zip or legacy); repeat for one table row each")
           ->required();
       sub.add_option("--arch", a->archs,
                      "Architecture (ginnet, grconvnet, ggcnn, rginnet); default: the file's metadata, else its "
                      "parameter names. Once for all checkpoints or once per --checkpoint");
       sub.add_option("--channel-size", a->channel_sizes, "Channel size (default: from the weights); once or per checkpoint");
       sub.add_option("--input-channels", a->input_channels,
                      "Input channels 1/3/4 (default: from the weights); once or per checkpoint");
       sub.add_option("--data", a->data, "Dataset root folder")->required();
       sub.add_option("--dataset", a->dataset, "cornell, jacquard or auto (from the folder layout)")->capture_default_str();
       sub.add_option("--split", a->split, "Test images: all, seq:F, shuffle:F:SEED, fold:K/N, ids:FILE")
           ->capture_default_str();
       sub.add_option("--top-k", a->top_k, "Grasps per image; success if any one matches")->capture_default_str();
       sub.add_option("--iou", a->iou, "IoU threshold (success when IoU > T)")->capture_default_str();
       sub.add_flag("--iou-sweep", a->iou_sweep, "Add accuracy columns at IoU 0.25/0.30/0.35/0.40");
       sub.add_option("--min-distance", a->min_distance, "Peak search window half-size and border (px)")
           ->capture_default_str();
       sub.add_option("--threshold", a->threshold, "Quality peak threshold (strict)")->capture_default_str();
       sub.add_flag("--smooth-angle", a->smooth_angle, "Blur cos/sin before atan2 (no wrap-around artefact)");
       sub.add_option("--batch-size", a->batch_size, "Images per forward pass (forward ms are per image)")
           ->capture_default_str();
       sub.add_option("--min-valid-depth", a->min_valid_depth,
                      "Refuse a depth image with fewer valid pixels (finite, >= 0) than this fraction; the missing "
                      "pixels of the others are filled and reported")
           ->capture_default_str();
       sub.add_option("--json", a->json, "Write results with per-image decisions as JSON");
       sub.add_option("--csv", a->csv, "Write per-image results as CSV");
       sub.add_option("--vis", a->vis, "Write one PNG per image (crop, GT and predicted grasps, maps) here");
       sub.add_option("--frame", a->frame,
                      "Instead of the reference framing (a crop around the labels), frame each image as grasp predict "
                      "--crop does (tiles, whole, center, or x,y), at --crop-size: the accuracy on camera frames");
       sub.add_option("--crop-size", a->crop_size,
                      "With --frame: the side of the square the network reads, and of the tiles (224 as trained; 0 "
                      "with center or x,y = the largest the frame holds, a multiple of 32)")
           ->capture_default_str();
       sub.add_option("--scale", a->scale, "With --frame: resize each image by this factor first")
           ->capture_default_str();
       sub.add_option("--sheet", a->sheet,
                      "Write one contact sheet (.png or .jpg) of the whole split (crops, GT and predicted grasps, green/red "
                      "success frames); with several checkpoints one per checkpoint, FILE's name + _LABEL");
       grasp::cli::add_precision_option(sub, a->precision);
       return [a] {
         grasp::cli::apply_precision(a->precision);
         return run_eval(*a);
       };
     }});

}  // namespace
