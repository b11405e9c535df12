// Grasp rectangle geometry with the reference conventions.
#include "common/grasp.h"

namespace grasp {

double GraspRect::angle() const {
  const double dx = pts[1].c - pts[0].c;
  const double dy = pts[1].r - pts[0].r;
  return floor_mod(std::atan2(-dy, dx) + M_PI / 2, M_PI) - M_PI / 2;
}

double GraspRect::length() const { return std::hypot(pts[1].r - pts[0].r, pts[1].c - pts[0].c); }
double GraspRect::width() const { return std::hypot(pts[2].r - pts[1].r, pts[2].c - pts[1].c); }

PointRC GraspRect::center() const {
  PointRC m;
  for (const auto& p : pts) {
    m.r += p.r / 4;
    m.c += p.c / 4;
  }
  return m;
}

PointRC GraspRect::int_center() const {
  const PointRC m = center();
  return {std::trunc(m.r), std::trunc(m.c)};
}

GraspRect Grasp::to_rect() const {
  const double xo = std::cos(angle), yo = std::sin(angle);
  const double half_l = length / 2, half_w = width / 2;
  const PointRC e1{center.r + half_l * yo, center.c - half_l * xo};
  const PointRC e2{center.r - half_l * yo, center.c + half_l * xo};
  const PointRC off{half_w * xo, half_w * yo};
  GraspRect rect;
  rect.pts[0] = {e1.r - off.r, e1.c - off.c};
  rect.pts[1] = {e2.r - off.r, e2.c - off.c};
  rect.pts[2] = {e2.r + off.r, e2.c + off.c};
  rect.pts[3] = {e1.r + off.r, e1.c + off.c};
  return rect;
}

}  // namespace grasp
