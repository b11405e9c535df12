// The transformation law of grasp maps: a similarity transform of the image moves the quality and
// width maps with it and shifts the grasp angle (cos 2θ, sin 2θ rotate by 2φ; a flip negates sin 2θ).
#pragma once
#include <vector>

#include "common/grasp.h"

namespace grasp::data {

// A similarity transform of a size x size output plane, applied in this order: rotation by
// `rotation` radians (counter-clockwise on screen) and scaling by `scale` about the plane's centre
// ((size - 1) / 2, (size - 1) / 2), a shift by (shift_r, shift_c) pixels, then an optional
// left-right mirror (c -> size - 1 - c), as the sample pipeline mirrors.
struct PlaneTransform {
  double rotation = 0;
  double scale = 1;
  double shift_r = 0, shift_c = 0;
  bool flip = false;
};

// Where point p of the plane goes.
PointRC transform_point(const PlaneTransform& t, PointRC p, int size);
// Each corner moved (the rectangle's angle moves by the rotation, and is mirrored by the flip).
GraspRect transform_rect(const PlaneTransform& t, const GraspRect& rect, int size);

// The grasp maps [4, size, size] (pos, cos 2θ, sin 2θ, width as draw_targets writes them) of the
// transformed image: every output pixel reads its source pixel (nearest neighbour, so that no two
// grasps' angles are blended), the angle maps are then rotated by 2 x rotation (sin 2θ negated by a
// flip) and the width map scaled by `scale` (clipped at 1, exact for widths under the clip).
// Pixels outside every grasp, and those whose source lies outside the plane, hold draw_targets'
// background (pos 0, cos 2θ 1, sin 2θ 0, width 0); `valid` (size x size, optional) marks with 1 the
// pixels whose source is inside the plane.
std::vector<float> transform_grasp_maps(const std::vector<float>& maps, int size, const PlaneTransform& t,
                                        std::vector<float>* valid = nullptr);

// The network input [channels, size, size] of the transformed image (the same geometry as
// transform_point): every output pixel reads its source bilinearly; a source outside the plane reads
// 0 (the normalised input's mean).
std::vector<float> transform_planes(const std::vector<float>& planes, int channels, int size, const PlaneTransform& t);

}  // namespace grasp::data
