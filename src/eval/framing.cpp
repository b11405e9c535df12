// Framing a camera frame for the network: one crop, the whole frame, or stitched tiles.
#include "eval/framing.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "common/suggest.h"
#include "eval/detect.h"
#include "eval/post_process.h"

namespace grasp::eval {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

int round_up(int n, int stride) { return (n + stride - 1) / stride * stride; }

// Network maps of one window → detected grasps in full-image pixels (the window's offset added).
void detect_in(PredictResult& out, const RawOutputs& raw, const EvalOptions& options, int valid_rows, int valid_cols) {
  out.maps = post_process(raw.pos, raw.cos, raw.sin, raw.width, options.post);
  // No peak in the padding: its quality is below any threshold while detecting, zero afterwards.
  auto set_padding = [&](float value) {
    for (int r = 0; r < out.maps.q.rows; ++r)
      for (int c = 0; c < out.maps.q.cols; ++c)
        if (r >= valid_rows || c >= valid_cols) out.maps.q.at(r, c) = value;
  };
  set_padding(std::numeric_limits<float>::lowest());
  out.grasps = detect_grasps(out.maps, options.detect);
  set_padding(0.0f);
  for (Grasp& g : out.grasps) g.center = {g.center.r + out.crop.top, g.center.c + out.crop.left};
}

PredictResult predict_crop(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, PointRC center, int side,
                           const EvalOptions& options) {
  GRASP_CHECK(side >= kFrameStride && side <= std::min(rgb.rows, rgb.cols), "expected a crop of ", kFrameStride,
              " px up to the ", rgb.cols, " x ", rgb.rows, " frame, got ", side);
  return predict_grasps(model, rgb, depth, center, options, side);
}

// The whole frame, padded at the bottom and right (edges replicated) to a multiple of the stride.
PredictResult predict_whole(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, const EvalOptions& options) {
  GRASP_CHECK(rgb.rows >= kFrameStride && rgb.cols >= kFrameStride, "expected a frame of at least ", kFrameStride,
              " x ", kFrameStride, " px, got ", rgb.cols, " x ", rgb.rows);
  const int rows = round_up(rgb.rows, kFrameStride), cols = round_up(rgb.cols, kFrameStride);
  cv::Mat rgb_padded = rgb, depth_padded = depth;
  if (rows != rgb.rows || cols != rgb.cols) {
    cv::copyMakeBorder(rgb, rgb_padded, 0, rows - rgb.rows, 0, cols - rgb.cols, cv::BORDER_REPLICATE);
    if (!depth.empty())
      cv::copyMakeBorder(depth, depth_padded, 0, rows - rgb.rows, 0, cols - rgb.cols, cv::BORDER_REPLICATE);
  }
  PredictResult out;
  out.crop = crop_input(rgb_padded, depth_padded, cv::Rect(0, 0, cols, rows), input_channels_for(model.config));
  const auto t0 = std::chrono::steady_clock::now();
  const RawOutputs raw = forward_windows(model, {out.crop}).front();
  out.forward_ms = ms_since(t0);
  detect_in(out, raw, options, rgb.rows, rgb.cols);
  return out;
}

// Tile origins along an axis of `length`: every half tile, the last one flush with the end.
std::vector<int> tile_origins(int length, int tile) {
  std::vector<int> origins;
  for (int p = 0; p + tile < length; p += tile / 2) origins.push_back(p);
  origins.push_back(length - tile);
  return origins;
}

// The part of the axis tile i owns: from the midpoint with the previous tile's centre to the
// midpoint with the next one's (the frame's ends for the first and last), within tile i since the
// tiles overlap by half.
std::pair<int, int> owned_span(const std::vector<int>& origins, size_t i, int tile, int length) {
  auto centre = [&](size_t k) { return origins[k] + tile / 2; };
  const int lo = i == 0 ? 0 : (centre(i - 1) + centre(i)) / 2;
  const int hi = i + 1 == origins.size() ? length : (centre(i) + centre(i + 1)) / 2;
  return {lo, hi};
}

PredictResult predict_tiles(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, int tile,
                            const EvalOptions& options) {
  GRASP_CHECK(tile >= kFrameStride && tile % kFrameStride == 0, "expected a tile side that is a multiple of ",
              kFrameStride, " px, got ", tile);
  GRASP_CHECK(rgb.rows >= tile && rgb.cols >= tile, "expected a frame of at least one ", tile, " px tile, got ",
              rgb.cols, " x ", rgb.rows, " (use 'whole')");
  const std::vector<int> ys = tile_origins(rgb.rows, tile), xs = tile_origins(rgb.cols, tile);
  std::vector<CroppedInput> windows;
  for (int y : ys)
    for (int x : xs) windows.push_back(crop_input(rgb, depth, cv::Rect(x, y, tile, tile), input_channels_for(model.config)));
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<RawOutputs> raw = forward_windows(model, windows);
  PredictResult out;
  out.forward_ms = ms_since(t0);
  RawOutputs stitched{Map(rgb.rows, rgb.cols), Map(rgb.rows, rgb.cols), Map(rgb.rows, rgb.cols), Map(rgb.rows, rgb.cols)};
  for (size_t i = 0; i < ys.size(); ++i) {
    const auto [r0, r1] = owned_span(ys, i, tile, rgb.rows);
    for (size_t j = 0; j < xs.size(); ++j) {
      const auto [c0, c1] = owned_span(xs, j, tile, rgb.cols);
      const RawOutputs& t = raw[i * xs.size() + j];
      for (int r = r0; r < r1; ++r)
        for (int c = c0; c < c1; ++c) {
          const int tr = r - ys[i], tc = c - xs[j];
          stitched.pos.at(r, c) = t.pos.at(tr, tc);
          stitched.cos.at(r, c) = t.cos.at(tr, tc);
          stitched.sin.at(r, c) = t.sin.at(tr, tc);
          stitched.width.at(r, c) = t.width.at(tr, tc);
        }
    }
  }
  out.crop.rows = rgb.rows;
  out.crop.cols = rgb.cols;
  out.crop.channels = windows.front().channels;
  out.crop.rgb = rgb.clone();  // no single input was read: crop.input stays empty
  detect_in(out, stitched, options, rgb.rows, rgb.cols);
  return out;
}

}  // namespace

Framing parse_framing(const std::string& text, int crop_size, const std::string& option) {
  Framing f;
  f.crop_size = crop_size;
  GRASP_CHECK(crop_size >= 0, "--crop-size: expected 0 or a positive number of pixels, got ", crop_size);
  if (text == "whole") {
    f.mode = FramingMode::kWhole;
  } else if (text == "tiles") {
    f.mode = FramingMode::kTiles;
  } else if (text == "center" || text == "centre") {
    f.mode = FramingMode::kCrop;
  } else {
    const size_t comma = text.find(',');
    GRASP_CHECK(comma != std::string::npos, option, ": expected 'tiles', 'whole', 'center' or 'x,y' (column,row), got '",
                text, "'", did_you_mean(text, {"tiles", "whole", "center"}));
    const std::string xs = text.substr(0, comma), ys = text.substr(comma + 1);
    char *x_end = nullptr, *y_end = nullptr;
    const double x = std::strtod(xs.c_str(), &x_end), y = std::strtod(ys.c_str(), &y_end);
    GRASP_CHECK(!xs.empty() && !ys.empty() && *x_end == 0 && *y_end == 0 && std::isfinite(x) && std::isfinite(y),
                option, ": expected 'x,y' with two numbers (column,row), got '", text, "'");
    GRASP_CHECK(x >= 0 && y >= 0, option, ": expected a pixel (x, y >= 0), got x=", x, ", y=", y);
    f.mode = FramingMode::kCrop;
    f.at_center = false;
    f.x = x;
    f.y = y;
  }
  GRASP_CHECK(f.mode == FramingMode::kCrop || f.mode == FramingMode::kWhole || crop_size > 0,
              "--crop-size: expected a positive side with ", option, " ", text, ", got 0");
  return f;
}

std::string to_string(const Framing& f) {
  const std::string size = f.crop_size > 0 ? std::to_string(f.crop_size) + " px" : "largest square";
  switch (f.mode) {
    case FramingMode::kWhole: return "whole";
    case FramingMode::kTiles: return "tiles, " + size;
    case FramingMode::kCrop: break;
  }
  return f.at_center ? "center, " + size : str_cat("crop at ", f.x, ",", f.y, ", ", size);
}

PredictResult predict_framed(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth, const Framing& framing,
                             const EvalOptions& options, std::string* note) {
  auto say = [&](const std::string& text) {
    if (note) *note = text;
  };
  if (framing.scale != 1.0) {  // the frame resized to the training scale; grasps back in frame pixels
    GRASP_CHECK(std::isfinite(framing.scale) && framing.scale > 0, "--scale: expected a positive factor, got ",
                framing.scale);
    const cv::Size size(std::max(1, int(std::lround(rgb.cols * framing.scale))),
                        std::max(1, int(std::lround(rgb.rows * framing.scale))));
    cv::Mat rgb_s, depth_s;
    cv::resize(rgb, rgb_s, size, 0, 0, framing.scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    if (!depth.empty()) cv::resize(depth, depth_s, size, 0, 0, cv::INTER_NEAREST);
    Framing scaled = framing;
    scaled.scale = 1.0;
    scaled.x *= framing.scale;
    scaled.y *= framing.scale;
    std::string inner;
    PredictResult out = predict_framed(model, rgb_s, depth_s, scaled, options, &inner);
    for (Grasp& g : out.grasps) {
      g.center = {g.center.r / framing.scale, g.center.c / framing.scale};
      g.length /= framing.scale;
      g.width /= framing.scale;
    }
    say(str_cat("resized by ", framing.scale, " to ", size.width, " x ", size.height, ", ", inner));
    return out;
  }
  const PointRC centre{double(rgb.rows / 2), double(rgb.cols / 2)};
  switch (framing.mode) {
    case FramingMode::kCrop: {
      PointRC at = centre;
      if (!framing.at_center) {
        GRASP_CHECK(framing.x < rgb.cols && framing.y < rgb.rows, "--crop: expected a pixel inside the ", rgb.cols,
                    " x ", rgb.rows, " image, got x=", framing.x, ", y=", framing.y);
        at = {framing.y, framing.x};
      }
      const int side = framing.crop_size > 0 ? framing.crop_size : std::min(rgb.rows, rgb.cols) / kFrameStride * kFrameStride;
      PredictResult out = predict_crop(model, rgb, depth, at, side, options);
      say(str_cat("crop ", side, " px at top ", out.crop.top, ", left ", out.crop.left));
      return out;
    }
    case FramingMode::kWhole: {
      PredictResult out = predict_whole(model, rgb, depth, options);
      say(str_cat("whole frame (", out.crop.cols, " x ", out.crop.rows, " read)"));
      return out;
    }
    case FramingMode::kTiles: {
      PredictResult out = predict_tiles(model, rgb, depth, framing.crop_size, options);
      say(str_cat("tiles of ", framing.crop_size, " px overlapping by half"));
      return out;
    }
  }
  GRASP_FAIL("predict_framed: unknown framing mode");
}

}  // namespace grasp::eval
