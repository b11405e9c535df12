// Per-image evaluation from raw network maps, accumulation, and the Markdown / JSON / CSV writers.
#pragma once
#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/grasp.h"
#include "eval/detect.h"
#include "eval/post_process.h"
#include "eval/rect_metric.h"

namespace grasp::eval {

struct EvalOptions {
  PostProcessOptions post;
  DetectOptions detect;  // detect.peaks.num_peaks = top-k (1 = the reference protocol)
  MetricOptions metric;
};

// The four raw output planes of a network for one image, each [H, W].
struct RawOutputs {
  Map pos;
  Map cos;
  Map sin;
  Map width;
};

// One image's outcome. `grasp` is the predicted grasp that reached max_iou (the top-1 grasp with
// top-1 detection); empty when no peak passed the threshold (success false, max_iou 0).
struct ImageResult {
  std::string id;  // sample name, e.g. "pcd0100"
  bool success = false;
  double max_iou = 0;
  std::optional<Grasp> grasp;
  std::vector<Grasp> grasps;  // every detected grasp, strongest first
  double forward_ms = 0;      // network forward time, filled in by the caller
  double total_ms = 0;        // load + forward + post-processing + metric, filled in by the caller
  std::vector<std::string> warnings;  // what decoding changed (filled depth pixels...), from DecodedImages
};

// Measures milliseconds since construction (or the last restart) on the steady clock.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  void restart() { start_ = std::chrono::steady_clock::now(); }
  double ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Detection + metric on already filtered maps against the image's positive GT rectangles
// (in the same [H, W] pixel frame as the maps).
ImageResult evaluate_maps(const std::string& id, const GraspMaps& maps, const std::vector<GraspRect>& gts,
                          const EvalOptions& opts = {});

// post_process + evaluate_maps. When `maps_out` is given it receives the filtered maps (for --vis).
ImageResult evaluate_image(const std::string& id, const RawOutputs& raw, const std::vector<GraspRect>& gts,
                           const EvalOptions& opts = {}, GraspMaps* maps_out = nullptr);

// Accumulated results of one checkpoint on one dataset split (one table row).
struct EvalResult {
  std::string checkpoint;  // row label, e.g. the weights file stem
  std::string dataset;     // "cornell", "jacquard"
  std::string split;       // the --split spec
  double iou_threshold = 0.25;
  int epoch = 0;           // the checkpoint's completed training epochs, when a run reports it (0: not given)
  std::vector<ImageResult> per_image;

  void add(ImageResult r) { per_image.push_back(std::move(r)); }
  int images() const { return int(per_image.size()); }
  int correct() const;                           // successes at the configured threshold
  int correct_at(double iou_threshold) const;    // successes if the threshold were `iou_threshold`
  double accuracy() const;                       // correct / images (0 for no image)
  double mean_forward_ms() const;
  double mean_total_ms() const;
};

// The IoU thresholds of --iou-sweep.
inline const std::vector<double>& default_iou_sweep() {
  static const std::vector<double> sweep = {0.25, 0.30, 0.35, 0.40};
  return sweep;
}

// Markdown table, one row per result: checkpoint, dataset, split, images, correct, accuracy,
// mean forward ms, mean total ms per image, then one "acc@t" column per sweep threshold.
std::string markdown_table(const std::vector<EvalResult>& results, const std::vector<double>& iou_sweep = {});

// {"checkpoint", "dataset", "split", "iou_threshold", "images", "correct", "accuracy",
//  "timing": {"mean_forward_ms", "mean_total_ms"},
//  "per_image": [{"id", "success", "max_iou", "grasp": {"center_rc", "angle", "length", "width",
//  "quality"} or null}]}
nlohmann::json to_json(const EvalResult& result);
// Several checkpoints: a JSON array of to_json objects; one checkpoint: the object itself.
void write_json(const std::filesystem::path& path, const std::vector<EvalResult>& results);

// Per-image CSV: checkpoint,id,success,max_iou,center_r,center_c,angle,length,width,quality,forward_ms,total_ms
// (grasp fields empty when there is no grasp).
std::string to_csv(const std::vector<EvalResult>& results);
void write_csv(const std::filesystem::path& path, const std::vector<EvalResult>& results);

}  // namespace grasp::eval
