// The test-time views `grasp suggest` shows a model each image in: transforms it was trained to answer
// alike (its own training augmentation: quarter turns for the reference's rotate90, else a mirror and
// the +-rotate_deg tilt), so that a model that has learnt an image gives the same grasp in each; and
// the way back from a view's pixels to the image's.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/grasp.h"
#include "data/augment.h"

namespace grasp::label {

// Mirror (left-right) first, then quarter turns clockwise on screen, then a tilt about the centre
// (degrees, counter-clockwise on screen; the image keeps its size, edges replicated).
struct View {
  bool mirror = false;
  int quarter_turns = 0;  // 0..3
  double tilt_deg = 0;
};

// The views for a model trained with `augment`: rotate90 → the four quarter turns; otherwise the image,
// its mirror when augment.flip, and tilts of +-augment.rotate_deg when it is > 0; with neither, the
// image and tilts of +-5 degrees (small enough for any convolutional model to answer alike).
std::vector<View> views_for(const data::AugmentOptions& augment);

std::string to_string(const View& view);  // "turn90", "mirror", "tilt-15", "identity", ...

// The image (any type, [H, W] or [H, W, C]) as the view shows it: [W, H] after an odd quarter turn.
cv::Mat apply_view(const cv::Mat& image, const View& view);

// A point of the view (row, col) in the pixels of the original image of `original` size.
PointRC to_original(PointRC p, const View& view, cv::Size original);

// A grasp found in the view, in the original image (its corners moved back one by one).
GraspRect to_original(const GraspRect& rect, const View& view, cv::Size original);

}  // namespace grasp::label
