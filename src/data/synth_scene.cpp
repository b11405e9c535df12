// Synthetic scenes: camera geometry and seeded sampling of table-top objects.
#include "data/synth_scene.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "data/synth_random.h"

namespace grasp::data {

const char* to_string(SynthShape shape) {
  switch (shape) {
    case SynthShape::kBox: return "box";
    case SynthShape::kCylinder: return "cylinder";
    case SynthShape::kBar: return "bar";
    case SynthShape::kMug: return "mug";
  }
  return "?";
}

double SynthObject::top() const {
  switch (shape) {
    case SynthShape::kBar: return 2 * radius;
    default: return height;
  }
}

double SynthObject::footprint_radius() const {
  switch (shape) {
    case SynthShape::kBox: return std::hypot(half_length, half_width);
    case SynthShape::kCylinder: return radius;
    case SynthShape::kBar: return std::hypot(half_length, radius);
    case SynthShape::kMug: return radius + handle_reach + handle_tube;
  }
  return 0;
}

Eigen::Vector3d SynthCamera::position() const {
  return {0.0, -height_above_table * std::tan(tilt), height_above_table};
}

Eigen::Matrix3d SynthCamera::rotation() const {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(1, 0, 0);
  r.col(1) = Eigen::Vector3d(0, -std::cos(tilt), -std::sin(tilt));
  r.col(2) = Eigen::Vector3d(0, std::sin(tilt), -std::cos(tilt));
  return r;
}

Eigen::Vector2d SynthCamera::project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d p = rotation().transpose() * (world - position());
  return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
}

Eigen::Vector3d SynthCamera::ray(double col, double row) const {
  return (rotation() * Eigen::Vector3d((col - cx) / fx, (row - cy) / fy, 1.0)).normalized();
}

namespace {

// A saturated-enough colour (BGR) from hue/saturation/value.
cv::Vec3d hsv_color(double h, double s, double v) {
  const double c = v * s, x = c * (1 - std::abs(std::fmod(h / 60.0, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  if (h < 60) r = c, g = x;
  else if (h < 120) r = x, g = c;
  else if (h < 180) g = c, b = x;
  else if (h < 240) g = x, b = c;
  else if (h < 300) r = x, b = c;
  else r = c, b = x;
  return {b + m, g + m, r + m};
}

SynthObject sample_object(Rng& rng) {
  SynthObject o;
  const double u = rng.uniform();
  o.shape = u < 0.35 ? SynthShape::kBox : u < 0.6 ? SynthShape::kCylinder : u < 0.8 ? SynthShape::kBar : SynthShape::kMug;
  o.yaw = rng.uniform(-M_PI, M_PI);
  switch (o.shape) {
    case SynthShape::kBox:
      o.half_length = rng.uniform(0.02, 0.07);
      o.half_width = rng.uniform(0.012, std::min(0.036, o.half_length));
      o.height = rng.uniform(0.015, 0.08);
      break;
    case SynthShape::kCylinder:
      o.radius = rng.uniform(0.015, 0.037);
      o.height = rng.uniform(0.03, 0.12);
      break;
    case SynthShape::kBar:
      o.radius = rng.uniform(0.008, 0.02);
      o.half_length = rng.uniform(0.04, 0.09);
      break;
    case SynthShape::kMug:
      o.radius = rng.uniform(0.03, 0.042);
      o.inner_radius = o.radius - rng.uniform(0.004, 0.007);
      o.height = rng.uniform(0.06, 0.10);
      o.floor = 0.008;
      o.handle_tube = rng.uniform(0.005, 0.007);
      o.handle_reach = rng.uniform(0.018, 0.028);
      o.handle_low = o.height * rng.uniform(0.2, 0.3);
      o.handle_high = o.height * rng.uniform(0.75, 0.85);
      break;
  }
  o.color = hsv_color(rng.uniform(0, 360), rng.uniform(0.35, 0.95), rng.uniform(0.25, 0.85));
  return o;
}

}  // namespace

SynthScene sample_scene(uint64_t seed, const SynthOptions& opt) {
  GRASP_CHECK(opt.min_objects >= 1 && opt.max_objects >= opt.min_objects && opt.max_objects <= 6,
              "synth: expected 1 <= min_objects <= max_objects <= 6, got ", opt.min_objects, ", ", opt.max_objects);
  Rng rng(seed);
  SynthScene s;
  s.camera.height_above_table = rng.uniform(opt.min_camera_height, opt.max_camera_height);
  s.camera.tilt = rng.uniform(0, opt.max_tilt_deg) * M_PI / 180;
  const double table_v = rng.uniform(0.7, 0.95);
  s.table_color = hsv_color(rng.uniform(20, 50), rng.uniform(0.0, 0.35), table_v);
  const double az = rng.uniform(-M_PI, M_PI), el = rng.uniform(50, 80) * M_PI / 180;
  s.light = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  s.texture_seed = rng.next();
  const int count = rng.uniform_int(opt.min_objects, opt.max_objects);
  // Objects near the image centre (Cornell-like: a 224 px crop around the grasps holds them),
  // 2 cm apart at least: rejection sampling.
  for (int k = 0, tries = 0; k < count && tries < 200; ++tries) {
    SynthObject o = sample_object(rng);
    o.center = {rng.uniform(-0.07, 0.07), rng.uniform(-0.05, 0.05)};
    bool free = true;
    for (const auto& other : s.objects)
      free &= (o.center - other.center).norm() > o.footprint_radius() + other.footprint_radius() + 0.02;
    if (!free) continue;
    s.objects.push_back(o);
    ++k;
  }
  return s;
}

SynthSample generate_synth_sample(uint64_t seed, int index, const SynthOptions& options) {
  const uint64_t base = derive_seed(seed, static_cast<uint64_t>(index));
  uint64_t stream = base;
  // A scene whose objects give no positive grasp (none fits the gripper, say) would be a Cornell
  // image with an empty cpos file, which no reader takes: the next scene of the same stream instead.
  constexpr int kTries = 50;
  for (int attempt = 0; attempt < kTries; ++attempt) {
    SynthSample sample;
    sample.scene = sample_scene(splitmix64(stream), options);
    sample.render = render_scene(sample.scene, splitmix64(stream), options);
    make_synth_grasps(sample, splitmix64(stream), options);
    if (!sample.positive.empty()) return sample;
  }
  GRASP_FAIL("synth: image ", index, " of seed ", seed, ": no scene of ", kTries,
             " drawn has a positive grasp (gripper_max_opening ", options.gripper_max_opening, " m)");
}

}  // namespace grasp::data
