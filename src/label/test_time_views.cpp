// Quarter turns of an image and their inverse on points and rectangles.
#include "label/test_time_views.h"

#include <opencv2/core.hpp>

namespace grasp::label {

std::string to_string(View view) {
  switch (view) {
    case View::kTurn0: return "turn0";
    case View::kTurn90: return "turn90";
    case View::kTurn180: return "turn180";
    case View::kTurn270: return "turn270";
  }
  return "?";
}

cv::Mat apply_view(const cv::Mat& image, View view) {
  cv::Mat out;
  switch (view) {
    case View::kTurn0: return image.clone();
    case View::kTurn90: cv::rotate(image, out, cv::ROTATE_90_CLOCKWISE); break;
    case View::kTurn180: cv::rotate(image, out, cv::ROTATE_180); break;
    case View::kTurn270: cv::rotate(image, out, cv::ROTATE_90_COUNTERCLOCKWISE); break;
  }
  return out;
}

PointRC to_original(PointRC p, View view, cv::Size original) {
  const double h = original.height - 1, w = original.width - 1;  // pixel centres at integers
  switch (view) {
    case View::kTurn0: return p;
    case View::kTurn90: return {h - p.c, p.r};     // view (r', c') shows original (H-1-c', r')
    case View::kTurn180: return {h - p.r, w - p.c};
    case View::kTurn270: return {p.c, w - p.r};    // view (r', c') shows original (c', W-1-r')
  }
  return p;
}

GraspRect to_original(const GraspRect& rect, View view, cv::Size original) {
  GraspRect out;
  for (int k = 0; k < 4; ++k) out.pts[k] = to_original(rect.pts[k], view, original);
  return out;
}

}  // namespace grasp::label
