// Antipodal grasp rectangles for synthetic scenes, checked against the geometry and the render.
#include <algorithm>
#include <cmath>

#include "data/synth_random.h"
#include "data/synth_scene.h"

namespace grasp::data {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kFingerThickness = 0.008;  // metres along the opening axis

Vector2d perp(const Vector2d& u) { return {-u.y(), u.x()}; }
Vector2d dir(double angle) { return {std::cos(angle), std::sin(angle)}; }

// A top-down parallel-jaw grasp on the table: jaws at centre +- axis * opening / 2, each `jaw` wide.
struct TableGrasp {
  Vector2d centre;
  Vector2d axis;  // unit, the opening direction
  double opening = 0, jaw = 0;
  double top = 0;  // height of the rectangle's plane (object top under the grasp)
  double tip = 0;  // height the finger tips must reach
  int object = -1;
};

// Sample points of an object part's top-down footprint (world xy) at or above the finger tips.
std::vector<Vector2d> grid_in_rect(const Vector2d& c, double yaw, double hx, double hy, int nx, int ny) {
  std::vector<Vector2d> pts;
  const Vector2d ex = dir(yaw), ey = perp(ex);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const double a = nx == 1 ? 0 : -hx + 2 * hx * i / (nx - 1), b = ny == 1 ? 0 : -hy + 2 * hy * j / (ny - 1);
      pts.push_back(c + a * ex + b * ey);
    }
  return pts;
}

std::vector<Vector2d> grid_in_annulus(const Vector2d& c, double r0, double r1, double a0, double a1, int nr, int na) {
  std::vector<Vector2d> pts;
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < na; ++j) {
      const double r = nr == 1 ? r1 : r0 + (r1 - r0) * i / (nr - 1);
      const double a = na == 1 ? a0 : a0 + (a1 - a0) * j / (na - 1);
      pts.push_back(c + r * dir(a));
    }
  return pts;
}

// Centres the grasp on the part's slice under the jaws and sets the opening to slice + clearance.
// Returns false when the jaws' strip misses the part.
bool fit_to_slice(const std::vector<Vector2d>& part, double clearance, TableGrasp& g) {
  const Vector2d v = perp(g.axis);
  double lo = 1e9, hi = -1e9;
  for (const auto& p : part) {
    const Vector2d q = p - g.centre;
    if (std::abs(q.dot(v)) > g.jaw / 2) continue;
    lo = std::min(lo, q.dot(g.axis));
    hi = std::max(hi, q.dot(g.axis));
  }
  if (lo > hi) return false;
  g.centre += g.axis * ((lo + hi) / 2);
  g.opening = (hi - lo) + 2 * clearance;
  return true;
}

// Top-down envelope of the scene: the highest object surface over table point `xy` (0 = table),
// and which object it belongs to (-1 = table).
double surface_height(const SynthScene& scene, const Vector2d& xy, int* object = nullptr) {
  double best = 0;
  int best_id = -1;
  for (size_t k = 0; k < scene.objects.size(); ++k) {
    const SynthObject& o = scene.objects[k];
    const Vector2d q = xy - o.center;
    const double x = q.dot(dir(o.yaw)), y = q.dot(perp(dir(o.yaw))), rho = q.norm();
    double h = -1;
    switch (o.shape) {
      case SynthShape::kBox:
        if (std::abs(x) <= o.half_length && std::abs(y) <= o.half_width) h = o.height;
        break;
      case SynthShape::kCylinder:
        if (rho <= o.radius) h = o.height;
        break;
      case SynthShape::kBar:
        if (std::abs(x) <= o.half_length && std::abs(y) <= o.radius) h = o.radius + std::sqrt(o.radius * o.radius - y * y);
        break;
      case SynthShape::kMug: {
        if (rho <= o.inner_radius) h = o.floor;
        else if (rho <= o.radius) h = o.height;
        // Handle loop (towards +x in the mug frame): highest tube point over (x, y).
        for (int i = 0; i <= 64; ++i) {
          const double sp = i / 64.0;
          const double lx = o.radius - o.handle_tube + (o.handle_reach + o.handle_tube) * std::sin(M_PI * sp);
          const double lz = o.handle_low + (o.handle_high - o.handle_low) * sp;
          const double d2 = o.handle_tube * o.handle_tube - (x - lx) * (x - lx) - y * y;
          if (d2 >= 0) h = std::max(h, lz + std::sqrt(d2));
        }
        break;
      }
    }
    if (h > best) best = h, best_id = static_cast<int>(k);
  }
  if (object) *object = best_id;
  return best;
}

class GraspChecker {
 public:
  GraspChecker(const SynthSample& s) : s_(s) {}

  bool inside_image(const Vector2d& px, double margin = 1) const {
    return px.x() >= margin && px.y() >= margin && px.x() <= s_.scene.camera.width - 1 - margin &&
           px.y() <= s_.scene.camera.height - 1 - margin;
  }

  Vector2d pixel(const Vector2d& xy, double z) const { return s_.scene.camera.project({xy.x(), xy.y(), z}); }

  // Highest surface over a patch of the grasp frame ([a0, a1] along the axis, [b0, b1] across),
  // and whether an object other than `skip_object` rises above the finger tips there. False when
  // part of the patch leaves the image.
  bool patch(const TableGrasp& g, double a0, double a1, double b0, double b1, int skip_object, double& max_height,
             bool& other_object) const {
    const Vector2d v = perp(g.axis);
    max_height = 0;
    other_object = false;
    const int n = 9;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const Vector2d xy = g.centre + (a0 + (a1 - a0) * i / (n - 1)) * g.axis + (b0 + (b1 - b0) * j / (n - 1)) * v;
        if (!inside_image(pixel(xy, g.top))) return false;
        int id = -1;
        const double h = surface_height(s_.scene, xy, &id);
        max_height = std::max(max_height, h);
        if (id >= 0 && id != skip_object && h > g.tip) other_object = true;
      }
    return true;
  }

  // Both jaws descend to g.tip without touching anything; nothing else between them.
  bool feasible(const TableGrasp& g, double max_opening) const {
    if (g.opening > max_opening || g.opening <= 0) return false;
    double h = 0;
    bool other = false;
    const double half = g.opening / 2;
    for (const double side : {-1.0, 1.0}) {
      const double a0 = side * half, a1 = side * (half + kFingerThickness);
      if (!patch(g, std::min(a0, a1), std::max(a0, a1), -g.jaw / 2, g.jaw / 2, -2, h, other)) return false;
      if (h > g.tip - 0.003) return false;  // 3 mm margin over the table bumps
    }
    if (!patch(g, -half, half, -g.jaw / 2, g.jaw / 2, g.object, h, other)) return false;
    return !other;
  }

  // The rectangle in image coordinates (Cornell order: p0 -> p1 along the opening).
  bool to_rect(const TableGrasp& g, GraspRect& rect) const {
    const Vector2d a = pixel(g.centre - g.axis * (g.opening / 2), g.top);
    const Vector2d b = pixel(g.centre + g.axis * (g.opening / 2), g.top);
    const Vector2d v = perp(g.axis);
    const Vector2d ja = pixel(g.centre - v * (g.jaw / 2), g.top), jb = pixel(g.centre + v * (g.jaw / 2), g.top);
    const Vector2d c = pixel(g.centre, g.top);
    Grasp gr;
    gr.center = {c.y(), c.x()};
    gr.angle = std::atan2(-(b.y() - a.y()), b.x() - a.x());
    gr.length = (b - a).norm();
    gr.width = (jb - ja).norm();
    rect = gr.to_rect();
    for (const auto& p : rect.pts)
      if (!inside_image({p.c, p.r})) return false;
    return true;
  }

 private:
  const SynthSample& s_;
};

// One candidate family per object: where a grasp may go, its axis, its part and its tip height.
struct Candidate {
  TableGrasp grasp;
  std::vector<Vector2d> part;
};

std::vector<Candidate> positive_candidates(const SynthObject& o, int id, Rng& rng) {
  std::vector<Candidate> out;
  auto add = [&](const Vector2d& centre, double axis_angle, double top, double tip, const std::vector<Vector2d>& part) {
    Candidate c;
    c.grasp.centre = centre;
    c.grasp.axis = dir(axis_angle);
    c.grasp.jaw = rng.uniform(0.014, 0.028);
    c.grasp.top = top;
    c.grasp.tip = tip;
    c.grasp.object = id;
    c.part = part;
    out.push_back(c);
  };
  const Vector2d ex = dir(o.yaw), ey = perp(ex);
  auto jitter = [&] { return rng.uniform(-8, 8) * M_PI / 180; };
  // Stratified positions in [-extent, extent]: grasps spread over the whole graspable length.
  auto spread = [&](int k, int n, double extent) { return extent * (-1 + 2 * (k + rng.uniform(0.15, 0.85)) / n); };
  switch (o.shape) {
    case SynthShape::kBox: {
      const auto part = grid_in_rect(o.center, o.yaw, o.half_length, o.half_width, 29, 15);
      const double tip = o.height - std::min(0.02, 0.7 * o.height);
      const int n = rng.uniform_int(3, 5);
      for (int k = 0; k < n; ++k) {  // across the short side, along the long one
        add(o.center + spread(k, n, 0.8 * o.half_length) * ex, o.yaw + M_PI / 2 + jitter(), o.height, tip, part);
      }
      for (int k = 0; k < 2; ++k) {  // across the long side (kept only if it fits the gripper)
        const double s = o.half_width * rng.uniform(-0.5, 0.5);
        add(o.center + s * ey, o.yaw + jitter(), o.height, tip, part);
      }
      break;
    }
    case SynthShape::kCylinder: {
      const auto part = grid_in_annulus(o.center, 0, o.radius, 0, 2 * M_PI, 12, 48);
      const double tip = o.height - std::min(0.025, 0.7 * o.height);
      const int n = rng.uniform_int(4, 6);
      const double a0 = rng.uniform(0, M_PI);
      for (int k = 0; k < n; ++k)
        add(o.center + 0.1 * o.radius * dir(rng.uniform(0, 2 * M_PI)), a0 + M_PI * k / n + jitter(), o.height, tip, part);
      break;
    }
    case SynthShape::kBar: {
      const auto part = grid_in_rect(o.center, o.yaw, o.half_length, o.radius, 37, 9);
      const int n = rng.uniform_int(3, 5);
      for (int k = 0; k < n; ++k) {
        add(o.center + spread(k, n, 0.85 * o.half_length) * ex, o.yaw + M_PI / 2 + jitter(), 2 * o.radius,
            0.9 * o.radius, part);
      }
      add(o.center, o.yaw + jitter(), 2 * o.radius, 0.9 * o.radius, part);  // end to end: usually too long
      break;
    }
    case SynthShape::kMug: {
      // Rim: one jaw inside, one outside, radial axis, away from the handle.
      const int n_rim = rng.uniform_int(2, 4);
      for (int k = 0; k < n_rim; ++k) {
        const double a = o.yaw + rng.uniform(50, 310) * M_PI / 180;
        const auto part = grid_in_annulus(o.center, o.inner_radius, o.radius, a - 0.5, a + 0.5, 4, 40);
        add(o.center + 0.5 * (o.radius + o.inner_radius) * dir(a), a + jitter() / 2, o.height, o.height - 0.015, part);
      }
      // Handle: across the loop's outer part.
      const double r_out = o.radius + o.handle_reach;
      const auto handle = grid_in_rect(o.center + (o.radius + 0.5 * o.handle_reach + 0.5 * o.handle_tube) * ex, o.yaw,
                                       0.5 * (o.handle_reach + o.handle_tube), o.handle_tube, 15, 7);
      const double handle_top = o.handle_low + 0.75 * (o.handle_high - o.handle_low) + o.handle_tube;
      for (int k = 0; k < rng.uniform_int(1, 2); ++k)
        add(o.center + (r_out - rng.uniform(0.2, 0.4) * o.handle_reach) * ex, o.yaw + M_PI / 2 + jitter(), handle_top,
            handle_top - 2 * o.handle_tube - 0.006, handle);
      // Whole body, closing across the handle direction.
      const auto body = grid_in_annulus(o.center, 0, o.radius, 0, 2 * M_PI, 12, 48);
      add(o.center, o.yaw + M_PI / 2 + jitter(), o.height, o.height - std::min(0.025, 0.5 * o.height), body);
      break;
    }
  }
  return out;
}

}  // namespace

void make_synth_grasps(SynthSample& sample, uint64_t seed, const SynthOptions& opt) {
  Rng rng(seed);
  const GraspChecker check(sample);
  sample.positive.clear();
  sample.negative.clear();
  const auto& objects = sample.scene.objects;
  for (size_t id = 0; id < objects.size(); ++id) {
    const SynthObject& o = objects[id];
    auto candidates = positive_candidates(o, static_cast<int>(id), rng);
    bool narrow_done = false, long_done = false;
    for (auto& cand : candidates) {
      const double clearance = rng.uniform(0.004, 0.015);
      TableGrasp g = cand.grasp;
      if (!fit_to_slice(cand.part, clearance, g)) continue;
      GraspRect rect;
      if (check.feasible(g, opt.gripper_max_opening) && check.to_rect(g, rect)) {
        sample.positive.push_back(rect);
        continue;
      }
      // Infeasible only because it is too wide: a bad grasp along an axis the gripper cannot span.
      if (!long_done && g.opening > opt.gripper_max_opening && check.to_rect(g, rect)) {
        sample.negative.push_back(rect);
        long_done = true;
      }
    }
    // Too narrow: the same kind of grasp with an opening well below the object's slice, so the
    // jaws would land on top of the object.
    for (int tries = 0; tries < 6 && !narrow_done && !candidates.empty(); ++tries) {
      const Candidate& cand = candidates[rng.uniform_int(0, static_cast<int>(candidates.size()) - 1)];
      TableGrasp g = cand.grasp;
      if (!fit_to_slice(cand.part, 0, g)) continue;
      g.opening *= rng.uniform(0.3, 0.6);
      double h = 0;
      bool other = false;
      GraspRect rect;
      if (!check.to_rect(g, rect)) continue;
      if (!check.patch(g, g.opening / 2, g.opening / 2 + kFingerThickness, -g.jaw / 2, g.jaw / 2, -2, h, other)) continue;
      if (h <= g.tip) continue;  // the jaw would not hit the object: not clearly bad
      sample.negative.push_back(rect);
      narrow_done = true;
    }
  }
  // Beside the objects: a rectangle on the bare table, nothing between the jaws.
  const int n_off = objects.empty() ? 0 : rng.uniform_int(1, 2);
  for (int k = 0, tries = 0; k < n_off && tries < 50; ++tries) {
    TableGrasp g;
    g.centre = {rng.uniform(-0.2, 0.2), rng.uniform(-0.15, 0.15)};
    g.axis = dir(rng.uniform(0, M_PI));
    g.opening = rng.uniform(0.03, 0.07);
    g.jaw = rng.uniform(0.014, 0.028);
    g.top = 0;
    g.tip = 0;
    bool near = false;
    for (const auto& o : objects) near |= (g.centre - o.center).norm() < o.footprint_radius() + g.opening / 2 + 0.02;
    GraspRect rect;
    if (near || !check.to_rect(g, rect)) continue;
    sample.negative.push_back(rect);
    ++k;
  }
}

}  // namespace grasp::data
