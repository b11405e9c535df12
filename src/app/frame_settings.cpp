// FrameSettings -> FrameOptions: the checks every front end shares.
#include "app/frame_settings.h"

#include <cmath>

#include "common/check.h"

namespace grasp::app {

FrameOptions frame_options(const FrameSettings& s, const SettingNames& names) {
  GRASP_CHECK(s.top_k >= 1, names.top_k, ": expected at least 1, got ", s.top_k);
  GRASP_CHECK(s.min_distance >= 1, names.min_distance, ": expected at least 1 pixel, got ", s.min_distance);
  FrameOptions o;
  o.eval.detect.peaks.num_peaks = s.top_k;
  o.eval.detect.peaks.min_distance = s.min_distance;
  o.eval.detect.peaks.threshold_abs = s.threshold;
  o.eval.post.smooth_cos_sin = s.smooth_angle;
  o.framing = eval::parse_framing(s.crop, s.crop_size, names.crop);
  GRASP_CHECK(s.scale > 0 && std::isfinite(s.scale), names.scale, ": expected a positive factor, got ", s.scale);
  o.framing.scale = s.scale;
  o.min_valid_depth = s.min_valid_depth;
  return o;
}

}  // namespace grasp::app
