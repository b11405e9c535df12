// Running a grasp network: on a dataset split (accuracy, used by `grasp eval` and training's
// validation) and on one RGB-D image (`grasp predict`), with no command-line concerns.
#pragma once
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "data/dataset.h"
#include "data/sample.h"
#include "eval/evaluator.h"
#include "nn/checkpoint.h"
#include "nn/models/grasp_model.h"

namespace grasp::eval {

// The data channels a model reads, from its input channel count: 4 RGB-D, 3 RGB, 1 depth.
// Throws grasp::Error for any other count.
data::InputChannels input_channels_for(const nn::ModelConfig& config);


struct EvalRunOptions {
  EvalOptions eval;        // post-processing, detection (detect.peaks.num_peaks = top-k), metric
  int output_size = 224;   // network input side
  int batch_size = 1;      // images per forward pass (larger batches are faster per image on CPU)
  std::optional<data::InputChannels> channels;  // default: input_channels_for(model.config)
  std::string label;       // EvalResult::checkpoint (the table's row label)
  std::string split;       // EvalResult::split (the split spec, for the table)
  data::TargetOptions target;  // how the samples' target maps are drawn (seen by on_batch)
  // Called after each forward pass with the raw outputs ([n, 1, S, S] each) and the n samples (their
  // input and target maps): a validation loss from the same forward.
  std::function<void(const nn::GraspOutput&, const std::vector<data::Sample>&)> on_batch;
};

// What the per-image callback sees, after each image (progress, visualisation).
struct EvalImageEvent {
  size_t position = 0;  // 1-based position in `indices`
  size_t total = 0;
  int correct_so_far = 0;
  const data::Sample& sample;      // the un-augmented sample (input [C, S, S], GT in crop pixels, RGB crop)
  const ImageResult& result;
  const GraspMaps& maps;           // filtered q / angle / width maps [S, S]
};
using EvalImageCallback = std::function<void(const EvalImageEvent&)>;

// Evaluates `model` on dataset images `indices` (in that order) with no augmentation, batch_size
// samples per forward pass, timed per image (forward_ms: the batch's forward time / its size;
// total_ms: the image's sample building, that forward share, post-processing and metric). Results
// do not depend on the batch size beyond float rounding in the kernels. The model runs in eval mode without gradient recording; its
// previous train/eval mode is restored on return (also when an exception leaves).
EvalResult evaluate_model(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& indices,
                          const EvalRunOptions& options = {}, const EvalImageCallback& on_image = {});

// --- One image -----------------------------------------------------------------------------------

// A network input cut from a full RGB-D image with the dataset normalisation (REFERENCE.md §4.1, no
// rotation or zoom): the size x size window centred at `center` (row, col; truncated to integers),
// left = max(0, min(c - size/2, cols - size)), top likewise; depth minus the crop mean clipped to
// [-1, 1]; RGB / 255 minus the scalar mean over the crop's pixels and channels; depth first.
struct CroppedInput {
  int top = 0, left = 0, rows = 0, cols = 0, channels = 0;
  std::vector<float> input;  // [channels, rows, cols]
  cv::Mat rgb;               // [rows, cols, 3] uint8 RGB crop (for figures)
};
// rgb: CV_8UC3 RGB [H, W, 3]; depth: CV_32FC1 metres [H, W], the same size, at least size x size.
// An RGB-only model (channels kRgb) needs no depth: pass an empty cv::Mat.
CroppedInput crop_input(const cv::Mat& rgb, const cv::Mat& depth, PointRC center, int size,
                        data::InputChannels channels);
// The same normalisation on any window inside the image (rectangular windows: whole frames).
CroppedInput crop_input(const cv::Mat& rgb, const cv::Mat& depth, const cv::Rect& window, data::InputChannels channels);
// The size x size window centred at `center` as crop_input places it (clamped inside rows x cols).
cv::Rect square_window(PointRC center, int size, int rows, int cols);

// One forward pass (eval mode, no gradients, mode restored) on windows of one shape, stacked into
// [N, C, H, W]; the four raw [H, W] planes of each.
std::vector<RawOutputs> forward_windows(nn::GraspModel& model, const std::vector<CroppedInput>& windows);

struct PredictResult {
  CroppedInput crop;
  GraspMaps maps;              // filtered maps in crop pixels [S, S]
  std::vector<Grasp> grasps;   // strongest first, in full-image pixels (crop offset added)
  double forward_ms = 0;
};

// Crops, runs `model` (eval mode, no gradients, mode restored) and detects up to
// options.detect.peaks.num_peaks grasps; centres are returned in full-image (row, col) pixels.
PredictResult predict_grasps(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, PointRC center,
                             const EvalOptions& options = {}, int size = 224);

}  // namespace grasp::eval
