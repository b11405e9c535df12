// Raw network outputs (pos, cos 2θ, sin 2θ, width) -> filtered quality / angle / width maps.
#pragma once
#include "eval/map.h"

namespace grasp::eval {

struct PostProcessOptions {
  double q_sigma = 2.0;       // Gaussian on the quality map
  double angle_sigma = 2.0;   // Gaussian on the angle map (or on cos/sin, see smooth_cos_sin)
  double width_sigma = 1.0;   // Gaussian on the width map, after scaling
  double width_scale = 150.0; // raw width -> pixels (the reference multiplies by 150, §9.4)
  double truncate = 4.0;      // kernel radius in sigmas
  // false (reference): angle = atan2(sin, cos) / 2, then blurred, so values near ±π/2 wrap badly.
  // true: blur cos and sin first, then angle = atan2(sin_s, cos_s) / 2 (no wrap-around artefact).
  bool smooth_cos_sin = false;
};

// The three maps detection works on, all [H, W]: quality, angle in radians [-π/2, π/2], width in px.
struct GraspMaps {
  Map q;
  Map angle;
  Map width;
};

// The reference post-processing (REFERENCE.md §5.1): q = G_σq(pos); angle = G_σa(atan2(sin, cos)/2);
// width = G_σw(width * scale). All four inputs must have the same shape [H, W].
GraspMaps post_process(const Map& pos, const Map& cos2t, const Map& sin2t, const Map& width,
                       const PostProcessOptions& opts = {});

}  // namespace grasp::eval
