// Ground-truth maps [pos, cos 2θ, sin 2θ, width/half] drawn from grasp rectangles, as the reference.
#pragma once
#include <vector>

#include "common/grasp.h"

namespace grasp::data {

// Which region of each GT rectangle is painted.
enum class TargetRegion {
  kCompact,        // correct: same centre and angle, length/3 along the grasp axis x full jaw width
  kReferenceBug,   // as shipped in GI-NNet: jaw width |p2-p1| along the axis x 30 px (parity studies only)
};

// What the quality map holds inside a region.
enum class TargetQuality {
  kBox,       // the reference: 1 everywhere in the region (later rectangles overwrite earlier ones)
  kGaussian,  // a 2-D Gaussian centred on the rectangle (sigma = a quarter of the region's extent on
              // each axis), so the map peaks at grasp centres; where regions overlap the larger
              // value wins, with its rectangle's angle and width
};

struct TargetOptions {
  TargetRegion region = TargetRegion::kCompact;
  TargetQuality quality = TargetQuality::kBox;
  double width_scale = 0;  // width map = clip(length, 0, scale) / scale; 0 = size / 2 (112 for 224)
};

// The region painted for one rectangle: Grasp{int centre, angle, length/3, width}.to_rect() (or the
// shipped-bug variant).
GraspRect target_region(const GraspRect& rect, TargetRegion region);

// Draws the maps for `rects` (in output pixels) on a size x size canvas, rectangles in order (later
// ones overwrite): inside a region pos = 1, angle = rect.angle(), width = rect.length(); outside
// pos = 0, angle = 0, width = 0. Returns [4, size, size]: pos, cos 2θ, sin 2θ, clip(width)/scale.
std::vector<float> draw_targets(const std::vector<GraspRect>& rects, int size, const TargetOptions& options = {});

}  // namespace grasp::data
