// Ray casting of synthetic scenes: boxes, cylinders, bars, mugs with handles on a textured table.
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "data/synth_random.h"
#include "data/synth_scene.h"

namespace grasp::data {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kNoHit = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-7;

struct Hit {
  double t = kNoHit;
  Vector3d normal{0, 0, 1};
  bool inside = false;  // mug interior (drawn darker)
};

void keep_nearest(Hit& best, double t, const Vector3d& n, bool inside = false) {
  if (t > kEps && t < best.t) best = {t, n, inside};
}

// Object frame: origin at the object's centre on the table, x along yaw.
struct Frame {
  Vector2d c;
  double cs, sn;
  explicit Frame(const SynthObject& o) : c(o.center), cs(std::cos(o.yaw)), sn(std::sin(o.yaw)) {}
  Vector3d to_local(const Vector3d& p) const {
    const double x = p.x() - c.x(), y = p.y() - c.y();
    return {cs * x + sn * y, -sn * x + cs * y, p.z()};
  }
  Vector3d dir_to_local(const Vector3d& d) const { return {cs * d.x() + sn * d.y(), -sn * d.x() + cs * d.y(), d.z()}; }
  Vector3d dir_to_world(const Vector3d& d) const { return {cs * d.x() - sn * d.y(), sn * d.x() + cs * d.y(), d.z()}; }
};

void hit_box(const Vector3d& o, const Vector3d& d, const Vector3d& lo, const Vector3d& hi, Hit& best) {
  double t0 = -kNoHit, t1 = kNoHit;
  int axis = -1;
  double sign = 0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < lo[a] || o[a] > hi[a]) return;
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    double s = -1;
    if (ta > tb) std::swap(ta, tb), s = 1;
    if (ta > t0) t0 = ta, axis = a, sign = s;
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || axis < 0) return;
  Vector3d n = Vector3d::Zero();
  n[axis] = sign;
  keep_nearest(best, t0, n);
}

// Roots of |(o + t d)_xy|^2 = r^2, ascending; false when the ray misses.
bool circle_roots(const Vector3d& o, const Vector3d& d, double r, double& t0, double& t1) {
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a < 1e-14) return false;
  const double b = o.x() * d.x() + o.y() * d.y(), c = o.x() * o.x() + o.y() * o.y() - r * r;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double q = std::sqrt(disc);
  t0 = (-b - q) / a;
  t1 = (-b + q) / a;
  return true;
}

// Upright cylinder (or mug when inner_radius > 0) in local coordinates.
void hit_upright(const Vector3d& o, const Vector3d& d, const SynthObject& ob, Hit& best) {
  const double R = ob.radius, h = ob.height;
  double t0 = 0, t1 = 0;
  if (circle_roots(o, d, R, t0, t1)) {
    const Vector3d p = o + t0 * d;
    if (p.z() >= 0 && p.z() <= h) keep_nearest(best, t0, Vector3d(p.x(), p.y(), 0).normalized());
  }
  if (std::abs(d.z()) > 1e-12) {
    const double tc = (h - o.z()) / d.z();
    const Vector3d p = o + tc * d;
    const double r2 = p.x() * p.x() + p.y() * p.y();
    const double rin = ob.shape == SynthShape::kMug ? ob.inner_radius : 0;
    if (r2 <= R * R && r2 >= rin * rin) keep_nearest(best, tc, Vector3d(0, 0, 1));
  }
  if (ob.shape != SynthShape::kMug) return;
  const double Ri = ob.inner_radius;
  if (circle_roots(o, d, Ri, t0, t1)) {  // inner wall seen from inside: the far root
    const Vector3d p = o + t1 * d;
    if (p.z() >= ob.floor && p.z() <= h) keep_nearest(best, t1, -Vector3d(p.x(), p.y(), 0).normalized(), true);
  }
  if (std::abs(d.z()) > 1e-12) {
    const double tf = (ob.floor - o.z()) / d.z();
    const Vector3d p = o + tf * d;
    if (p.x() * p.x() + p.y() * p.y() <= Ri * Ri) keep_nearest(best, tf, Vector3d(0, 0, 1), true);
  }
}

// Bar: a cylinder lying on the table with its axis along local x.
void hit_bar(const Vector3d& o, const Vector3d& d, const SynthObject& ob, Hit& best) {
  const double r = ob.radius, L = ob.half_length;
  // Circle in the (y, z - r) plane.
  const double a = d.y() * d.y() + d.z() * d.z();
  const double oy = o.y(), oz = o.z() - r;
  if (a > 1e-14) {
    const double b = oy * d.y() + oz * d.z(), c = oy * oy + oz * oz - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      const Vector3d p = o + t * d;
      if (std::abs(p.x()) <= L) keep_nearest(best, t, Vector3d(0, p.y(), p.z() - r).normalized());
    }
  }
  for (const double s : {-1.0, 1.0}) {
    if (std::abs(d.x()) < 1e-12) break;
    const double t = (s * L - o.x()) / d.x();
    const Vector3d p = o + t * d;
    if (p.y() * p.y() + (p.z() - r) * (p.z() - r) <= r * r) keep_nearest(best, t, Vector3d(s, 0, 0));
  }
}

void hit_capsule(const Vector3d& o, const Vector3d& d, const Vector3d& a, const Vector3d& b, double ra, Hit& best) {
  const Vector3d ba = b - a, oa = o - a;
  const double baba = ba.dot(ba), bard = ba.dot(d), baoa = ba.dot(oa), rdoa = d.dot(oa), oaoa = oa.dot(oa);
  const double A = baba - bard * bard, B = baba * rdoa - baoa * bard, C = baba * oaoa - baoa * baoa - ra * ra * baba;
  double h = B * B - A * C;
  double t = kNoHit;
  if (h >= 0 && A > 1e-14) {
    t = (-B - std::sqrt(h)) / A;
    const double y = baoa + t * bard;
    if (!(y > 0 && y < baba)) {
      const Vector3d oc = y <= 0 ? oa : Vector3d(o - b);
      const double Bc = d.dot(oc), Cc = oc.dot(oc) - ra * ra;
      h = Bc * Bc - Cc;
      t = h > 0 ? -Bc - std::sqrt(h) : kNoHit;
    }
  }
  if (!(t < kNoHit)) return;
  const Vector3d p = o + t * d, pa = p - a;
  const double s = std::clamp(pa.dot(ba) / baba, 0.0, 1.0);
  keep_nearest(best, t, (pa - s * ba) / ra);
}

// Points along the handle loop (local frame: handle towards +x), from the low to the high joint.
std::vector<Vector3d> handle_polyline(const SynthObject& ob) {
  std::vector<Vector3d> pts;
  const int n = 8;
  for (int k = 0; k <= n; ++k) {
    const double s = double(k) / n;
    const double x = ob.radius - ob.handle_tube + (ob.handle_reach + ob.handle_tube) * std::sin(M_PI * s);
    pts.emplace_back(x, 0.0, ob.handle_low + (ob.handle_high - ob.handle_low) * s);
  }
  return pts;
}

Hit intersect_object(const Vector3d& o_w, const Vector3d& d_w, const SynthObject& ob) {
  const Frame f(ob);
  const Vector3d o = f.to_local(o_w), d = f.dir_to_local(d_w);
  Hit best;
  switch (ob.shape) {
    case SynthShape::kBox:
      hit_box(o, d, {-ob.half_length, -ob.half_width, 0}, {ob.half_length, ob.half_width, ob.height}, best);
      break;
    case SynthShape::kCylinder: hit_upright(o, d, ob, best); break;
    case SynthShape::kBar: hit_bar(o, d, ob, best); break;
    case SynthShape::kMug: {
      hit_upright(o, d, ob, best);
      const auto pts = handle_polyline(ob);
      for (size_t k = 0; k + 1 < pts.size(); ++k) hit_capsule(o, d, pts[k], pts[k + 1], ob.handle_tube, best);
      break;
    }
  }
  best.normal = f.dir_to_world(best.normal);
  return best;
}

// Smooth value noise in [-1, 1] over the table (lattice spacing 1 in the argument's units).
double value_noise(double x, double y, uint64_t seed) {
  auto lattice = [seed](int64_t i, int64_t j) {
    uint64_t s = seed ^ (static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull) ^ (static_cast<uint64_t>(j) * 0xC2B2AE3D27D4EB4Full);
    return static_cast<double>(splitmix64(s) >> 11) * 0x1.0p-52 - 1.0;
  };
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy);
  const double u = x - fx, v = y - fy;
  const double su = u * u * (3 - 2 * u), sv = v * v * (3 - 2 * v);
  const double a = lattice(i, j), b = lattice(i + 1, j), c = lattice(i, j + 1), e = lattice(i + 1, j + 1);
  return (a * (1 - su) + b * su) * (1 - sv) + (c * (1 - su) + e * su) * sv;
}

}  // namespace

SynthRender render_scene(const SynthScene& scene, uint64_t noise_seed, const SynthOptions& opt) {
  const SynthCamera& cam = scene.camera;
  const int H = cam.height, W = cam.width;
  SynthRender out;
  out.bgr.create(H, W, CV_8UC3);
  out.depth.create(H, W, CV_32F);
  out.object_id.create(H, W, CV_32S);
  cv::Mat shade(H, W, CV_32FC3);  // [H, W, 3] linear colour in [0, 1]
  const Vector3d origin = cam.position();
  const Vector3d light = scene.light.normalized();
  const uint64_t tex = scene.texture_seed;

#pragma omp parallel for schedule(dynamic, 8)
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      const Vector3d d = cam.ray(c, r);
      Hit best;
      int id = -1;
      for (size_t k = 0; k < scene.objects.size(); ++k) {
        const Hit h = intersect_object(origin, d, scene.objects[k]);
        if (h.t < best.t) best = h, id = static_cast<int>(k);
      }
      cv::Vec3d base;
      if (id < 0) {  // table with low-frequency height bumps and a paper-like texture
        const double t0 = -origin.z() / d.z();
        const Vector3d p0 = origin + t0 * d;
        const double bump = opt.table_bump * value_noise(p0.x() / 0.07, p0.y() / 0.07, tex);
        best.t = (bump - origin.z()) / d.z();
        best.normal = Vector3d(0, 0, 1);
        const double grain = 0.05 * value_noise(p0.x() / 0.06, p0.y() / 0.06, tex ^ 0x5555) +
                             0.02 * value_noise(p0.x() / 0.004, p0.y() / 0.004, tex ^ 0xAAAA);
        base = scene.table_color * (1.0 + grain);
      } else {
        base = scene.objects[id].color * (best.inside ? 0.6 : 1.0);
      }
      const Vector3d p = origin + best.t * d;
      // Shadows: is the light blocked by an object?
      bool shadow = false;
      const Vector3d ps = p + best.normal * 1e-5;
      for (const auto& ob : scene.objects)
        if (intersect_object(ps, light, ob).t < kNoHit) {
          shadow = true;
          break;
        }
      const double diffuse = std::max(0.0, best.normal.dot(light)) * (shadow ? 0.2 : 1.0);
      const Vector3d half = (light - d).normalized();
      const double spec = id >= 0 && !shadow ? 0.12 * std::pow(std::max(0.0, best.normal.dot(half)), 40) : 0.0;
      const double k = 0.4 + 0.6 * diffuse;
      shade.at<cv::Vec3f>(r, c) = cv::Vec3f(static_cast<float>(base[0] * k + spec), static_cast<float>(base[1] * k + spec),
                                            static_cast<float>(base[2] * k + spec));
      out.depth.at<float>(r, c) = static_cast<float>(best.t);  // |d| = 1: distance from the camera centre
      out.object_id.at<int>(r, c) = id;
    }
  }
  // Optics blur and sensor noise (serial, so a seed gives the same image on any thread count).
  cv::GaussianBlur(shade, shade, cv::Size(3, 3), 0.6);
  Rng rng(noise_seed);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const cv::Vec3f s = shade.at<cv::Vec3f>(r, c);
      cv::Vec3b& px = out.bgr.at<cv::Vec3b>(r, c);
      for (int ch = 0; ch < 3; ++ch) px[ch] = cv::saturate_cast<uint8_t>(255.0 * s[ch] + rng.normal(0, 2.0));
      out.depth.at<float>(r, c) += static_cast<float>(rng.normal(0, opt.depth_noise));
    }
  return out;
}

}  // namespace grasp::data
