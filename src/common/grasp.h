// Grasp rectangles and grasps in image coordinates (row, col), with the reference conventions.
#pragma once
#include <array>
#include <cmath>
#include <vector>

namespace grasp {

struct PointRC {
  double r = 0;  // row (y)
  double c = 0;  // column (x)
};

// Floor modulo (Python's %): result in [0, m) for m > 0.
inline double floor_mod(double a, double m) { return a - m * std::floor(a / m); }

// A grasp rectangle: four corners in order; edge p0->p1 is the gripper-opening axis ("length"),
// edge p1->p2 the jaw size ("width").
struct GraspRect {
  std::array<PointRC, 4> pts{};

  // theta = ((atan2(-dy, dx) + pi/2) mod pi) - pi/2 with dx, dy along p0->p1; in [-pi/2, pi/2).
  double angle() const;
  double length() const;  // |p1 - p0|
  double width() const;   // |p2 - p1|
  PointRC center() const;      // mean of the corners
  PointRC int_center() const;  // mean of the corners truncated to integers (the reference's astype(int))
};

// A grasp: centre, angle (rad, counter-clockwise on screen), opening length and jaw width in pixels.
struct Grasp {
  PointRC center;
  double angle = 0;
  double length = 0;
  double width = 0;
  double quality = 0;

  // Corners as the reference builds them: long side along (dcol, drow) = (cos t, -sin t).
  GraspRect to_rect() const;
};

}  // namespace grasp
