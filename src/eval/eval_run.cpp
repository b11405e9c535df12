// Evaluating a model on a dataset split and predicting grasps on one RGB-D image.
#include "eval/eval_run.h"

#include <algorithm>
#include <cmath>

#include "autograd/grad_mode.h"
#include "autograd/tensor.h"
#include "common/check.h"
#include "common/safetensors.h"

namespace grasp::eval {

data::InputChannels input_channels_for(const nn::ModelConfig& config) {
  switch (config.input_channels) {
    case 4: return data::InputChannels::kRgbd;
    case 3: return data::InputChannels::kRgb;
    case 1: return data::InputChannels::kDepth;
    default: break;
  }
  GRASP_FAIL("model '", config.arch, "': expected 1 (depth), 3 (RGB) or 4 (RGB-D) input channels, got ",
             config.input_channels);
}

namespace {

// Puts a model in eval mode for a scope and restores its previous mode.
class EvalModeScope {
 public:
  explicit EvalModeScope(nn::GraspModel& model) : model_(model), was_training_(model.is_training()) { model_.eval(); }
  ~EvalModeScope() { model_.train(was_training_); }
  EvalModeScope(const EvalModeScope&) = delete;
  EvalModeScope& operator=(const EvalModeScope&) = delete;

 private:
  nn::GraspModel& model_;
  bool was_training_;
};

// One forward pass on n stacked [C, S, S] inputs ([n, C, S, S]); returns the four [S, S] planes of each.
std::vector<RawOutputs> forward_batch(nn::GraspModel& model, const std::vector<float>& input, int n, int channels,
                                      int rows, int cols, const std::function<void(const nn::GraspOutput&)>& seen) {
  GRASP_CHECK(channels == model.config.input_channels, "forward: model '", model.config.arch, "' expects ",
              model.config.input_channels, " input channels, got ", channels);
  ag::Tensor x = ag::Tensor::from_vector({n, channels, rows, cols}, input);  // [n, C, H, W]
  const nn::GraspOutput y = model.forward(x);
  for (const auto& [t, name] : {std::pair{&y.pos, "pos"}, {&y.cos, "cos"}, {&y.sin, "sin"}, {&y.width, "width"}})
    GRASP_CHECK(t->shape() == (ag::Shape{n, 1, rows, cols}), "forward: expected the ", name, " output [", n, ", 1, ",
                rows, ", ", cols, "], got ", t->shape());
  if (seen) seen(y);
  const size_t plane = size_t(rows) * cols;
  std::vector<RawOutputs> out;
  for (int i = 0; i < n; ++i) {
    auto at = [&](const ag::Tensor& t) { return Map::from(t.data() + i * plane, rows, cols); };
    out.push_back({at(y.pos), at(y.cos), at(y.sin), at(y.width)});
  }
  return out;
}

}  // namespace

EvalResult evaluate_model(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& indices,
                          const EvalRunOptions& options, const EvalImageCallback& on_image) {
  GRASP_CHECK(options.batch_size >= 1, "evaluate_model: expected a batch size of at least 1, got ", options.batch_size);
  data::SampleOptions sample_options;
  sample_options.output_size = options.output_size;
  sample_options.channels = options.channels ? *options.channels : input_channels_for(model.config);
  sample_options.target = options.target;
  const int channels = data::channel_count(sample_options.channels);
  GRASP_CHECK(channels == model.config.input_channels, "evaluate_model: model '", model.config.arch, "' expects ",
              model.config.input_channels, " input channels, but the data gives ", channels, " (",
              data::to_string(sample_options.channels), ")");
  for (size_t index : indices)
    GRASP_CHECK(index < dataset.size(), "evaluate_model: expected image indices below ", dataset.size(), " (",
                dataset.name(), " at ", dataset.root().string(), "), got ", index);

  EvalResult result;
  result.checkpoint = options.label;
  result.dataset = dataset.name();
  result.split = options.split;
  result.iou_threshold = options.eval.metric.iou_threshold;
  result.per_image.reserve(indices.size());

  EvalModeScope eval_mode(model);
  ag::NoGradGuard no_grad;
  const int size = options.output_size;
  const size_t per_sample = size_t(channels) * size * size;
  int correct = 0;
  for (size_t begin = 0; begin < indices.size(); begin += size_t(options.batch_size)) {
    const size_t n = std::min(indices.size() - begin, size_t(options.batch_size));
    std::vector<data::Sample> samples;
    std::vector<double> load_ms;
    std::vector<float> input(n * per_sample);  // [n, C, S, S]
    for (size_t k = 0; k < n; ++k) {
      Stopwatch load;
      samples.push_back(data::make_sample(dataset, indices[begin + k], {}, sample_options));
      GRASP_CHECK(samples.back().input.size() == per_sample, "evaluate_model: ", samples.back().id, ": expected ",
                  per_sample, " input values, got ", samples.back().input.size());
      std::copy(samples.back().input.begin(), samples.back().input.end(), input.begin() + k * per_sample);
      load_ms.push_back(load.ms());
    }
    Stopwatch forward;
    std::function<void(const nn::GraspOutput&)> seen;
    if (options.on_batch) seen = [&](const nn::GraspOutput& y) { options.on_batch(y, samples); };
    const std::vector<RawOutputs> raw = forward_batch(model, input, int(n), channels, size, size, seen);
    const double forward_ms = forward.ms() / double(n);  // the batch's forward time, shared equally
    for (size_t k = 0; k < n; ++k) {
      Stopwatch metric;
      GraspMaps maps;
      ImageResult r = evaluate_image(samples[k].id, raw[k], samples[k].gt, options.eval, &maps);
      r.forward_ms = forward_ms;
      r.total_ms = load_ms[k] + forward_ms + metric.ms();
      r.warnings = samples[k].warnings;
      correct += r.success ? 1 : 0;
      result.add(std::move(r));
      if (on_image) on_image({begin + k + 1, indices.size(), correct, samples[k], result.per_image.back(), maps});
    }
  }
  return result;
}

CroppedInput crop_input(const cv::Mat& rgb, const cv::Mat& depth, const cv::Rect& window, data::InputChannels channels) {
  GRASP_CHECK(rgb.type() == CV_8UC3, "crop_input: expected an 8-bit 3-channel RGB image, got OpenCV type ", rgb.type());
  const bool needs_depth = channels != data::InputChannels::kRgb;
  GRASP_CHECK(!needs_depth || !depth.empty(), "crop_input: a ", data::to_string(channels),
              " model needs a depth image, got none");
  if (!depth.empty()) {
    GRASP_CHECK(depth.type() == CV_32FC1, "crop_input: expected a float32 depth image, got OpenCV type ", depth.type());
    GRASP_CHECK(rgb.size() == depth.size(), "crop_input: expected RGB and depth of the same size, got ", rgb.cols, " x ",
                rgb.rows, " and ", depth.cols, " x ", depth.rows);
  }
  GRASP_CHECK(window.width > 0 && window.height > 0 && window.x >= 0 && window.y >= 0 &&
                  window.x + window.width <= rgb.cols && window.y + window.height <= rgb.rows,
              "crop_input: expected a ", window.width, " x ", window.height, " window at (", window.x, ", ", window.y,
              ") inside the ", rgb.cols, " x ", rgb.rows, " image");
  CroppedInput out;
  out.top = window.y;
  out.left = window.x;
  out.rows = window.height;
  out.cols = window.width;
  out.channels = data::channel_count(channels);
  out.rgb = rgb(window).clone();

  const int rows = out.rows, cols = out.cols;
  const size_t plane = static_cast<size_t>(rows) * cols;
  out.input.assign(out.channels * plane, 0.0f);
  size_t ch = 0;
  if (needs_depth) {  // depth - crop mean, clipped to [-1, 1]
    const cv::Mat d = depth(window);
    double sum = 0;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) sum += d.at<float>(r, c);
    const float mean = static_cast<float>(sum / static_cast<double>(plane));
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) out.input[size_t(r) * cols + c] = std::clamp(d.at<float>(r, c) - mean, -1.0f, 1.0f);
    ch = 1;
  }
  if (channels != data::InputChannels::kDepth) {  // RGB / 255 - scalar mean, channel-major
    float* dst = out.input.data() + ch * plane;
    double sum = 0;
    for (int r = 0; r < rows; ++r) {
      const uint8_t* p = out.rgb.ptr<uint8_t>(r);
      for (int c = 0; c < cols; ++c)
        for (int k = 0; k < 3; ++k) {
          const float v = static_cast<float>(p[c * 3 + k]) / 255.0f;
          dst[k * plane + size_t(r) * cols + c] = v;
          sum += v;
        }
    }
    const float mean = static_cast<float>(sum / (3.0 * static_cast<double>(plane)));
    for (size_t i = 0; i < 3 * plane; ++i) dst[i] -= mean;
  }
  return out;
}

cv::Rect square_window(PointRC center, int size, int rows, int cols) {
  GRASP_CHECK(size > 0 && rows >= size && cols >= size, "crop_input: expected an image of at least ", size, " x ",
              size, ", got ", cols, " x ", rows);
  GRASP_CHECK(std::isfinite(center.r) && std::isfinite(center.c), "crop_input: expected a finite crop centre, got (",
              center.r, ", ", center.c, ")");
  const int cr = static_cast<int>(std::trunc(center.r)), cc = static_cast<int>(std::trunc(center.c));
  return {std::max(0, std::min(cc - size / 2, cols - size)), std::max(0, std::min(cr - size / 2, rows - size)), size,
          size};
}

CroppedInput crop_input(const cv::Mat& rgb, const cv::Mat& depth, PointRC center, int size,
                        data::InputChannels channels) {
  GRASP_CHECK(rgb.type() == CV_8UC3, "crop_input: expected an 8-bit 3-channel RGB image, got OpenCV type ", rgb.type());
  return crop_input(rgb, depth, square_window(center, size, rgb.rows, rgb.cols), channels);
}

std::vector<RawOutputs> forward_windows(nn::GraspModel& model, const std::vector<CroppedInput>& windows) {
  GRASP_CHECK(!windows.empty(), "forward_windows: expected at least one window, got none");
  const CroppedInput& first = windows.front();
  std::vector<float> input;
  input.reserve(first.input.size() * windows.size());
  for (const CroppedInput& w : windows) {
    GRASP_CHECK(w.rows == first.rows && w.cols == first.cols && w.channels == first.channels,
                "forward_windows: expected windows of one shape [", first.channels, ", ", first.rows, ", ", first.cols,
                "], got [", w.channels, ", ", w.rows, ", ", w.cols, "]");
    input.insert(input.end(), w.input.begin(), w.input.end());
  }
  EvalModeScope eval_mode(model);
  ag::NoGradGuard no_grad;
  return forward_batch(model, input, int(windows.size()), first.channels, first.rows, first.cols, {});
}

PredictResult predict_grasps(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, PointRC center,
                             const EvalOptions& options, int size) {
  PredictResult out;
  out.crop = crop_input(rgb, depth, center, size, input_channels_for(model.config));
  Stopwatch forward;
  const RawOutputs raw = forward_windows(model, {out.crop}).front();
  out.forward_ms = forward.ms();
  out.maps = post_process(raw.pos, raw.cos, raw.sin, raw.width, options.post);
  out.grasps = detect_grasps(out.maps, options.detect);
  for (Grasp& g : out.grasps) g.center = {g.center.r + out.crop.top, g.center.c + out.crop.left};
  return out;
}

}  // namespace grasp::eval
