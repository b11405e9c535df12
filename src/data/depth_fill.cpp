// Choosing a depth filler by name, and the dispatch: kept apart from the inpaint fill so that code which
// only inpaints (the frame path, Python) does not pull in the CHOLMOD colorization.
#include "common/check.h"
#include "data/depth_fill.h"

namespace grasp::data {

DepthFiller parse_depth_filler(const std::string& name) {
  if (name == "inpaint") return DepthFiller::kInpaint;
  if (name == "colorization") return DepthFiller::kColorization;
  GRASP_FAIL("depth filler: expected inpaint or colorization, got \"", name, "\"");
}

std::string to_string(DepthFiller filler) {
  return filler == DepthFiller::kInpaint ? "inpaint" : "colorization";
}

cv::Mat fill_depth(const cv::Mat& depth, const cv::Mat& guide, DepthFiller filler, const ColorizationOptions& options) {
  return filler == DepthFiller::kInpaint ? fill_depth_inpaint(depth) : fill_depth_colorization(depth, guide, options);
}

}  // namespace grasp::data
