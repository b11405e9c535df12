// Test-time views (mirror, quarter turns, tilt) of an image and their inverse on points and rectangles.
#include "label/test_time_views.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace grasp::label {

std::vector<View> views_for(const data::AugmentOptions& augment) {
  if (augment.rotate90) return {{false, 0, 0}, {false, 1, 0}, {false, 2, 0}, {false, 3, 0}};
  std::vector<View> v = {{false, 0, 0}};
  if (augment.flip) v.push_back({true, 0, 0});
  const double tilt = augment.rotate_deg > 0 ? augment.rotate_deg : (augment.flip ? 0.0 : 5.0);
  if (tilt > 0) {
    v.push_back({false, 0, tilt});
    v.push_back({false, 0, -tilt});
  }
  return v;
}

std::string to_string(const View& view) {
  std::string s;
  if (view.mirror) s += "mirror";
  if (view.quarter_turns) s += (s.empty() ? "" : "+") + str_cat("turn", 90 * view.quarter_turns);
  if (view.tilt_deg != 0) s += (s.empty() ? "" : "+") + str_cat("tilt", view.tilt_deg > 0 ? "+" : "", view.tilt_deg);
  return s.empty() ? "identity" : s;
}

namespace {

// The tilt's affine map [2, 3] about the centre of an image of `size` (pixel centres at integers).
cv::Mat tilt_matrix(double deg, cv::Size size) {
  return cv::getRotationMatrix2D(cv::Point2f((size.width - 1) / 2.0f, (size.height - 1) / 2.0f), deg, 1.0);
}

}  // namespace

cv::Mat apply_view(const cv::Mat& image, const View& view) {
  GRASP_CHECK(view.quarter_turns >= 0 && view.quarter_turns <= 3, "test-time view: expected 0..3 quarter turns, got ",
              view.quarter_turns);
  cv::Mat out = image.clone();
  if (view.mirror) cv::flip(out, out, 1);
  static const cv::RotateFlags turn[] = {cv::ROTATE_90_CLOCKWISE, cv::ROTATE_180, cv::ROTATE_90_COUNTERCLOCKWISE};
  if (view.quarter_turns) cv::rotate(out, out, turn[view.quarter_turns - 1]);
  if (view.tilt_deg != 0) {
    cv::Mat tilted;
    const int interpolation = out.depth() == CV_8U ? cv::INTER_LINEAR : cv::INTER_NEAREST;  // depth: no blend across edges
    cv::warpAffine(out, tilted, tilt_matrix(view.tilt_deg, out.size()), out.size(), interpolation, cv::BORDER_REPLICATE);
    out = tilted;
  }
  return out;
}

PointRC to_original(PointRC p, const View& view, cv::Size original) {
  const cv::Size turned = view.quarter_turns % 2 ? cv::Size(original.height, original.width) : original;
  if (view.tilt_deg != 0) {  // undo the tilt: the inverse affine map of the turned image's
    cv::Mat inv;
    cv::invertAffineTransform(tilt_matrix(view.tilt_deg, turned), inv);
    const double x = inv.at<double>(0, 0) * p.c + inv.at<double>(0, 1) * p.r + inv.at<double>(0, 2);
    const double y = inv.at<double>(1, 0) * p.c + inv.at<double>(1, 1) * p.r + inv.at<double>(1, 2);
    p = {y, x};
  }
  const double h = original.height - 1, w = original.width - 1;  // of the mirrored, unturned image
  switch (view.quarter_turns) {
    case 1: p = {h - p.c, p.r}; break;  // view (r', c') shows (H-1-c', r')
    case 2: p = {h - p.r, w - p.c}; break;
    case 3: p = {p.c, w - p.r}; break;  // view (r', c') shows (c', W-1-r')
    default: break;
  }
  if (view.mirror) p.c = w - p.c;
  return p;
}

GraspRect to_original(const GraspRect& rect, const View& view, cv::Size original) {
  GraspRect out;
  for (int k = 0; k < 4; ++k) out.pts[k] = to_original(rect.pts[k], view, original);
  return out;
}

}  // namespace grasp::label
