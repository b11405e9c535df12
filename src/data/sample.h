// One network sample from a dataset image: the reference crop/rotate/zoom/normalise pipeline, the
// same geometry applied to the GT rectangles, and the target maps.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/grasp.h"
#include "data/dataset.h"
#include "data/targets.h"

namespace grasp::data {

// Which input channels the network gets; the order is always depth, R, G, B.
enum class InputChannels { kDepth, kRgb, kRgbd };
InputChannels parse_input_channels(const std::string& name);  // "depth" | "rgb" | "rgbd"
std::string to_string(InputChannels channels);
int channel_count(InputChannels channels);
// The channels in input order, e.g. {"depth", "R", "G", "B"} (`grasp info`).
std::vector<std::string> channel_names(InputChannels channels);
// How make_sample normalises the input channels, in one sentence (`grasp info`).
std::string input_normalisation(InputChannels channels);

// The geometric and photometric transform of one sample (identity by default). Geometric parts
// apply to the images and to the GT rectangles alike.
struct SampleTransform {
  double rotation = 0;  // radians, counter-clockwise on screen, about the GT centre (Cornell) or
                        // the image centre (Jacquard); the reference uses multiples of pi/2
  double zoom = 1;      // (0, 1]: keep the central zoom fraction and resize it back
  int shift_r = 0;      // crop window translation in output pixels (clamped inside a Cornell image)
  int shift_c = 0;
  bool flip = false;      // mirror the output left-right (after everything else)
  double brightness = 0;  // RGB offset as a fraction of 255 (mostly cancelled by the mean removal)
  double contrast = 1;    // RGB scaled about its mean
  double depth_ramp_r = 0;  // metres added to the depth per framed-region pixel down / right of its
  double depth_ramp_c = 0;  // centre (before the depth's mean is removed), on valid depth only
  bool operator==(const SampleTransform&) const = default;
};

struct SampleOptions {
  int output_size = 224;
  InputChannels channels = InputChannels::kRgbd;
  TargetOptions target;  // corrected compact rectangles by default
};

struct Sample {
  std::string id;
  size_t index = 0;  // dataset index
  int channels = 0;
  int size = 0;
  std::vector<float> input;   // [C, size, size]: depth - crop mean clipped to [-1, 1]; RGB/255 - mean
  std::vector<float> target;  // [4, size, size]: pos, cos 2θ, sin 2θ, width / (size / 2) clipped
  std::vector<GraspRect> gt;  // full positive GT rectangles after the same transforms (evaluation)
  // Where the crop came from: Cornell: its top-left corner in the rotated source image and the
  // rotation centre (the GT centre); Jacquard: 0, 0 and the image centre.
  int crop_top = 0, crop_left = 0;
  PointRC rotation_center;
  SampleTransform transform;
  cv::Mat rgb;  // [size, size, 3] uint8 RGB after all transforms, for visualisation
  std::vector<std::string> warnings;  // what decoding its images changed (DecodedImages::warnings)
};

// Builds sample `index` of `dataset` with `transform`. Cornell (framing kCropAroundGrasps) follows
// the reference exactly: rotate the full image about the GT centre (skimage rotate, bilinear,
// symmetric), crop, normalise depth, zoom; rectangles rotated/offset/zoomed with integer truncation.
// Jacquard (kResizeWhole) follows the reference too: rotate about the image centre, normalise depth
// at full size, zoom, then skimage-resize the whole image (resize_reference: Gaussian anti-aliasing,
// bilinear, 'reflect'); rectangles scaled by size / image side, rotated and zoomed about
// (size / 2, size / 2) with the reference's integer truncation.
Sample make_sample(const Dataset& dataset, size_t index, const SampleTransform& transform = {},
                   const SampleOptions& options = {});

// The GT centre used for the Cornell crop: the integer (truncated) mean of all corners.
PointRC grasp_center(const std::vector<GraspRect>& rects);

}  // namespace grasp::data
