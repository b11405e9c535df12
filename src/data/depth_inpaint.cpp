// The reference depth fill (DepthImage.inpaint): Navier-Stokes inpainting on a scaled, padded image.
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "common/check.h"
#include "data/depth_fill.h"

namespace grasp::data {

cv::Mat missing_depth_mask(const cv::Mat& depth) {
  GRASP_CHECK(depth.type() == CV_32FC1, "missing_depth_mask: expected a CV_32FC1 depth image, got type ", depth.type());
  cv::Mat mask(depth.size(), CV_8U);  // [H, W] 255 = missing
  for (int r = 0; r < depth.rows; ++r) {
    const float* d = depth.ptr<float>(r);
    uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; ++c) m[c] = (!std::isfinite(d[c]) || d[c] <= 0.0f) ? 255 : 0;
  }
  return mask;
}

namespace {

// Fills the NaN pixels of `img` ([H, W] CV_32F) with the mean of their finite 8-neighbours, ring by ring.
void fill_nan_from_neighbours(cv::Mat& img) {
  for (bool again = true; again;) {
    again = false;
    cv::Mat next = img.clone();
    for (int r = 0; r < img.rows; ++r)
      for (int c = 0; c < img.cols; ++c) {
        if (!std::isnan(img.at<float>(r, c))) continue;
        double sum = 0;
        int count = 0;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || rr >= img.rows || cc < 0 || cc >= img.cols) continue;
            const float v = img.at<float>(rr, cc);
            if (!std::isnan(v)) sum += v, ++count;
          }
        if (count > 0)
          next.at<float>(r, c) = static_cast<float>(sum / count);
        else
          again = true;
      }
    img = next;
  }
}

}  // namespace

cv::Mat fill_depth_inpaint(const cv::Mat& depth) { return fill_depth_inpaint(depth, missing_depth_mask(depth)); }

cv::Mat fill_depth_inpaint(const cv::Mat& depth, const cv::Mat& missing) {
  GRASP_CHECK(depth.type() == CV_32FC1 && !depth.empty(), "fill_depth_inpaint: expected a non-empty CV_32FC1 depth image, got type ",
              depth.type(), " size ", depth.cols, "x", depth.rows);
  GRASP_CHECK(missing.type() == CV_8UC1 && missing.size() == depth.size(),
              "fill_depth_inpaint: expected a CV_8U mask of the depth image's size, got type ", missing.type(), " size ",
              missing.cols, "x", missing.rows);
  const int known = static_cast<int>(depth.total()) - cv::countNonZero(missing);
  GRASP_CHECK(known > 0, "fill_depth_inpaint: every pixel is missing, nothing to propagate");
  cv::Mat clean = depth.clone();  // [H, W]; the missing pixels become 0 as in the reference
  clean.setTo(0.0f, missing);
  if (known == static_cast<int>(depth.total())) return clean;
  cv::Mat padded, mask;  // [H + 2, W + 2]; mask CV_8U, 255 where missing
  cv::copyMakeBorder(clean, padded, 1, 1, 1, 1, cv::BORDER_DEFAULT);
  cv::copyMakeBorder(missing, mask, 1, 1, 1, 1, cv::BORDER_DEFAULT);
  double min_v = 0, max_v = 0;
  cv::minMaxLoc(cv::abs(padded), &min_v, &max_v);
  if (max_v == 0) return clean;  // every known pixel is 0: so is the fill
  cv::Mat scaled = padded / max_v;
  // OpenCV 4.6's Navier-Stokes pass leaves isolated holes in the second row / column of its input
  // (here: the first row / column of the image) untouched. A NaN sentinel in the masked pixels marks
  // exactly those (the other outputs are bit-identical to a zero-filled input); they get the mean of
  // their filled neighbours afterwards.
  scaled.setTo(std::numeric_limits<float>::quiet_NaN(), mask);
  cv::Mat filled;
  cv::inpaint(scaled, mask, filled, 1.0, cv::INPAINT_NS);
  cv::Mat out = filled(cv::Rect(1, 1, depth.cols, depth.rows)) * max_v;
  fill_nan_from_neighbours(out);
  clean.copyTo(out, missing == 0);  // known pixels exactly as given (the scaling round trip may move an ulp)
  return out;
}

}  // namespace grasp::data
