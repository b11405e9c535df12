// Post-processing of raw grasp maps, reproducing inference/post_process.py in float32.
#include "eval/post_process.h"

#include <cmath>

#include "eval/gaussian.h"

namespace grasp::eval {

namespace {

// atan2(sin, cos) / 2 per pixel, in float32 like torch.atan2 on float tensors.
Map half_angle(const Map& cos2t, const Map& sin2t) {
  Map out(cos2t.rows, cos2t.cols);
  for (size_t i = 0; i < out.data.size(); ++i) out.data[i] = std::atan2(sin2t.data[i], cos2t.data[i]) / 2.0f;
  return out;
}

}  // namespace

GraspMaps post_process(const Map& pos, const Map& cos2t, const Map& sin2t, const Map& width,
                       const PostProcessOptions& opts) {
  GRASP_CHECK(pos.same_shape(cos2t) && pos.same_shape(sin2t) && pos.same_shape(width),
              "post_process: expected pos, cos, sin, width of one shape, got [", pos.rows, ", ", pos.cols, "], [",
              cos2t.rows, ", ", cos2t.cols, "], [", sin2t.rows, ", ", sin2t.cols, "], [", width.rows, ", ",
              width.cols, "]");
  GraspMaps maps;
  maps.q = gaussian_filter(pos, opts.q_sigma, opts.truncate);
  if (opts.smooth_cos_sin) {
    maps.angle = half_angle(gaussian_filter(cos2t, opts.angle_sigma, opts.truncate),
                            gaussian_filter(sin2t, opts.angle_sigma, opts.truncate));
  } else {
    maps.angle = gaussian_filter(half_angle(cos2t, sin2t), opts.angle_sigma, opts.truncate);
  }
  Map scaled(width.rows, width.cols);
  const float scale = static_cast<float>(opts.width_scale);  // numpy: float32 array * float -> float32
  for (size_t i = 0; i < scaled.data.size(); ++i) scaled.data[i] = width.data[i] * scale;
  maps.width = gaussian_filter(scaled, opts.width_sigma, opts.truncate);
  return maps;
}

}  // namespace grasp::eval
