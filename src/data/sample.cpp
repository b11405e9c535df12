// The per-sample preprocessing pipeline (reference semantics, REFERENCE.md §4.1 and §10).
#include "data/sample.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "common/check.h"
#include "data/resample.h"
#include "data/resize_reference.h"

namespace grasp::data {

InputChannels parse_input_channels(const std::string& name) {
  if (name == "depth") return InputChannels::kDepth;
  if (name == "rgb") return InputChannels::kRgb;
  if (name == "rgbd") return InputChannels::kRgbd;
  GRASP_FAIL("input channels: expected depth, rgb or rgbd, got \"", name, "\"");
}

std::string to_string(InputChannels channels) {
  switch (channels) {
    case InputChannels::kDepth: return "depth";
    case InputChannels::kRgb: return "rgb";
    case InputChannels::kRgbd: return "rgbd";
  }
  return "?";
}

int channel_count(InputChannels channels) {
  return channels == InputChannels::kDepth ? 1 : channels == InputChannels::kRgb ? 3 : 4;
}

std::vector<std::string> channel_names(InputChannels channels) {
  std::vector<std::string> names;
  if (channels != InputChannels::kRgb) names.push_back("depth");
  if (channels != InputChannels::kDepth) names.insert(names.end(), {"R", "G", "B"});
  return names;
}

// Keep in step with make_sample's input block below.
std::string input_normalisation(InputChannels channels) {
  const std::string depth =
      "depth in metres (missing pixels filled) minus its mean over the framed region (Cornell: the crop around the "
      "grasps, Jacquard: the whole image), clipped to [-1, 1]";
  const std::string rgb = "R, G, B divided by 255, minus one mean over all three channels of the input";
  switch (channels) {
    case InputChannels::kDepth: return depth;
    case InputChannels::kRgb: return rgb;
    case InputChannels::kRgbd: return depth + "; " + rgb;
  }
  return "?";
}

PointRC grasp_center(const std::vector<GraspRect>& rects) {
  GRASP_CHECK(!rects.empty(), "grasp_center: expected at least one rectangle, got none");
  double sr = 0, sc = 0;
  for (const auto& rect : rects)
    for (const auto& p : rect.pts) sr += p.r, sc += p.c;
  const double n = 4.0 * rects.size();
  return {std::trunc(sr / n), std::trunc(sc / n)};
}

namespace {

// Output pixels per source pixel, the source region and the rotation of one sample.
struct Framing2D {
  int top = 0, left = 0;  // region origin in the (rotated) source image
  int height = 0, width = 0;
  double center_r = 0, center_c = 0;  // rotation centre in source pixels
};

// The reference's point rotation: R = [[cos(-a), sin(-a)], [-sin(-a), cos(-a)]] on (row, col).
PointRC rotate_point(const PointRC& p, double angle, double cr, double cc) {
  const double dr = p.r - cr, dc = p.c - cc;
  const double ca = std::cos(-angle), sa = std::sin(-angle);
  return {ca * dr + sa * dc + cr, -sa * dr + ca * dc + cc};
}

// Cornell rectangles exactly as GraspRectangles.rotate/offset/zoom (each step cast to int).
GraspRect transform_rect_reference(GraspRect rect, double angle, const Framing2D& f, double zoom, int size) {
  const double half = size / 2;  // output_size // 2
  const double inv = 1.0 / zoom;
  for (auto& p : rect.pts) {
    PointRC q = rotate_point(p, angle, f.center_r, f.center_c);
    q = {std::trunc(q.r) - f.top, std::trunc(q.c) - f.left};
    p = {std::trunc(inv * (q.r - half) + half), std::trunc(inv * (q.c - half) + half)};
  }
  return rect;
}

// Jacquard rectangles exactly as the reference's get_gtbb: corners scaled by size / image side
// (GraspRectangles.load_from_jacquard_file, 224 / 1024), then GraspRectangles.rotate about
// (size / 2, size / 2) and .zoom about the same point, each cast to int. The window shift (not in
// the reference) is applied in output pixels between the two.
GraspRect transform_rect_jacquard(GraspRect rect, double angle, const Framing2D& f, double zoom, int size) {
  const double scale_r = static_cast<double>(size) / f.height, scale_c = static_cast<double>(size) / f.width;
  const double half = size / 2;  // output_size // 2
  const double inv = 1.0 / zoom;
  const double off_r = f.top * scale_r, off_c = f.left * scale_c;
  for (auto& p : rect.pts) {
    PointRC q = rotate_point({p.r * scale_r, p.c * scale_c}, angle, half, half);
    q = {std::trunc(q.r) - off_r, std::trunc(q.c) - off_c};
    p = {std::trunc(inv * (q.r - half) + half), std::trunc(inv * (q.c - half) + half)};
  }
  return rect;
}

// The [top, top + h) x [left, left + w) region of `src` rotated by `deg` about (cr, cc).
cv::Mat rotated_region(const cv::Mat& src, double deg, const Framing2D& f) {
  const cv::Rect region(f.left, f.top, f.width, f.height);
  if (deg == 0 && (region & cv::Rect(0, 0, src.cols, src.rows)) == region) return src(region).clone();
  const InverseAffine map = skimage_rotation(deg, f.center_c, f.center_r);
  return warp_bilinear_symmetric(src, map, region.size(), {f.left, f.top});
}

// DepthImage.normalise: subtract the mean, clip to [-1, 1].
// Adds the plane slope_r * (r - centre) + slope_c * (c - centre) to the finite, positive depths.
void add_depth_ramp(cv::Mat& depth, double slope_r, double slope_c) {
  if (slope_r == 0 && slope_c == 0) return;
  const double cr = (depth.rows - 1) / 2.0, cc = (depth.cols - 1) / 2.0;
  for (int r = 0; r < depth.rows; ++r) {
    float* p = depth.ptr<float>(r);
    for (int c = 0; c < depth.cols; ++c)
      if (std::isfinite(p[c]) && p[c] > 0) p[c] += static_cast<float>(slope_r * (r - cr) + slope_c * (c - cc));
  }
}

void normalise_depth(cv::Mat& depth) {
  double sum = 0;
  for (int r = 0; r < depth.rows; ++r) {
    const float* p = depth.ptr<float>(r);
    for (int c = 0; c < depth.cols; ++c) sum += p[c];
  }
  const float mean = static_cast<float>(sum / static_cast<double>(depth.total()));
  for (int r = 0; r < depth.rows; ++r) {
    float* p = depth.ptr<float>(r);
    for (int c = 0; c < depth.cols; ++c) p[c] = std::clamp(p[c] - mean, -1.0f, 1.0f);
  }
}

// Mirrors [4, size, size] target maps left-right; the angle changes sign, so sin 2θ does too.
void mirror_targets(std::vector<float>& target, int size) {
  const size_t plane = static_cast<size_t>(size) * size;
  for (int k = 0; k < 4; ++k)
    for (int r = 0; r < size; ++r) {
      float* row = target.data() + k * plane + static_cast<size_t>(r) * size;
      std::reverse(row, row + size);
      if (k == 2)
        for (int c = 0; c < size; ++c) row[c] = -row[c];
    }
}

void jitter_rgb(cv::Mat& rgb, double brightness, double contrast) {
  if (brightness == 0 && contrast == 1) return;
  const cv::Scalar m = cv::mean(rgb);
  const double mean = (m[0] + m[1] + m[2]) / 3;
  rgb.convertTo(rgb, CV_8U, contrast, (1 - contrast) * mean + brightness * 255.0);  // saturating
}

}  // namespace

Sample make_sample(const Dataset& dataset, size_t index, const SampleTransform& t, const SampleOptions& options) {
  const int size = options.output_size;
  GRASP_CHECK(size > 0, "make_sample: expected a positive output size, got ", size);
  GRASP_CHECK(t.zoom > 0 && t.zoom <= 1, "make_sample: expected a zoom in (0, 1], got ", t.zoom);
  const auto images = dataset.images(index);
  const auto& rects = dataset.rects(index);
  const int rows = images->depth.rows, cols = images->depth.cols;

  Framing2D f;
  const bool crop = dataset.framing() == Framing::kCropAroundGrasps;
  if (crop) {
    GRASP_CHECK(rows >= size && cols >= size, "make_sample: ", dataset.id(index), ": expected an image of at least ",
                size, " x ", size, ", got ", cols, " x ", rows);
    const PointRC c = grasp_center(rects);
    f.center_r = c.r, f.center_c = c.c;
    f.left = std::max(0, std::min(static_cast<int>(c.c) - size / 2 + t.shift_c, cols - size));
    f.top = std::max(0, std::min(static_cast<int>(c.r) - size / 2 + t.shift_r, rows - size));
    f.height = f.width = size;
  } else {
    f.center_r = rows / 2.0 - 0.5, f.center_c = cols / 2.0 - 0.5;  // skimage's default centre
    f.top = static_cast<int>(std::lround(t.shift_r * static_cast<double>(rows) / size));
    f.left = static_cast<int>(std::lround(t.shift_c * static_cast<double>(cols) / size));
    f.height = rows, f.width = cols;
  }

  const double deg = t.rotation / M_PI * 180.0;  // the reference's angle / np.pi * 180
  cv::Mat depth = rotated_region(images->depth, deg, f);
  cv::Mat rgb = rotated_region(images->rgb, deg, f);
  add_depth_ramp(depth, t.depth_ramp_r, t.depth_ramp_c);
  normalise_depth(depth);
  if (crop) {
    depth = zoom_center(depth, t.zoom);
    rgb = zoom_center(rgb, t.zoom);
    depth = resize_to(depth, {size, size});
    rgb = resize_to(rgb, {size, size});
  } else {
    // The reference's Jacquard order: zoom (crop the centre, resize back to full size), then
    // skimage resize of the whole image to size x size (Gaussian anti-aliasing, 'reflect').
    depth = resize_reference(zoom_center(depth, t.zoom), {size, size});
    rgb = resize_reference(zoom_center(rgb, t.zoom), {size, size});
  }
  if (t.flip) {
    cv::flip(depth, depth, 1);
    cv::flip(rgb, rgb, 1);
  }
  jitter_rgb(rgb, t.brightness, t.contrast);

  Sample s;
  s.id = dataset.id(index);
  s.warnings = images->warnings;
  s.index = index;
  s.size = size;
  s.channels = channel_count(options.channels);
  s.crop_top = crop ? f.top : 0;
  s.crop_left = crop ? f.left : 0;
  s.rotation_center = {f.center_r, f.center_c};
  s.transform = t;
  s.rgb = rgb;

  for (const auto& rect : rects)
    s.gt.push_back(crop ? transform_rect_reference(rect, t.rotation, f, t.zoom, size)
                        : transform_rect_jacquard(rect, t.rotation, f, t.zoom, size));
  // Targets are drawn before the flip and mirrored with the image, so a flipped sample is the
  // exact mirror of the unflipped one (re-rasterising mirrored rectangles would move the compact
  // regions by the truncation of their centres).
  s.target = draw_targets(s.gt, size, options.target);
  if (t.flip) {
    for (auto& g : s.gt)
      for (auto& p : g.pts) p.c = (size - 1) - p.c;
    mirror_targets(s.target, size);
  }

  // Input [C, size, size]: depth first, then R, G, B (channel_names and input_normalisation describe this).
  const size_t plane = static_cast<size_t>(size) * size;
  s.input.assign(static_cast<size_t>(s.channels) * plane, 0.0f);
  size_t ch = 0;
  if (options.channels != InputChannels::kRgb) {
    for (int r = 0; r < size; ++r) std::copy_n(depth.ptr<float>(r), size, s.input.data() + r * size);
    ch = 1;
  }
  if (options.channels != InputChannels::kDepth) {
    float* out = s.input.data() + ch * plane;
    double sum = 0;
    for (int r = 0; r < size; ++r) {
      const uint8_t* p = rgb.ptr<uint8_t>(r);
      for (int c = 0; c < size; ++c)
        for (int k = 0; k < 3; ++k) {
          const float v = static_cast<float>(p[c * 3 + k]) / 255.0f;
          out[k * plane + r * size + c] = v;
          sum += v;
        }
    }
    const float mean = static_cast<float>(sum / (3.0 * plane));
    for (size_t i = 0; i < 3 * plane; ++i) out[i] -= mean;
  }
  return s;
}

}  // namespace grasp::data
