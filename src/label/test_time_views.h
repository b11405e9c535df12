// The test-time views `grasp suggest` shows a model each image in: the image turned by 0, 90, 180 and
// 270 degrees, the transforms the reference training augments with (data/augment.h rotate90), so a
// model that has learnt an image answers with the same grasp in each; and the way back from a view's
// pixels to the image's.
#pragma once
#include <array>
#include <string>

#include <opencv2/core.hpp>

#include "common/grasp.h"

namespace grasp::label {

enum class View { kTurn0, kTurn90, kTurn180, kTurn270 };  // clockwise on screen
constexpr std::array<View, 4> kViews = {View::kTurn0, View::kTurn90, View::kTurn180, View::kTurn270};

std::string to_string(View view);  // "turn0", "turn90", ...

// The image (any type, [H, W] or [H, W, C]) as the view shows it: [W, H] for a quarter turn.
cv::Mat apply_view(const cv::Mat& image, View view);

// A point of the view (row, col) in the pixels of the original image of `original` size.
PointRC to_original(PointRC p, View view, cv::Size original);

// A grasp found in the view, in the original image (its corners moved back one by one).
GraspRect to_original(const GraspRect& rect, View view, cv::Size original);

}  // namespace grasp::label
