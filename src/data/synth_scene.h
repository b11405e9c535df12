// Synthetic Cornell-layout RGB-D table-top scenes: objects, camera, ray-cast render, antipodal grasps.
#pragma once
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/grasp.h"

namespace grasp::data {

enum class SynthShape { kBox, kCylinder, kBar, kMug };
const char* to_string(SynthShape shape);

// One object standing on the table (plane z = 0, metres, z up). `yaw` orients the box's long axis,
// the bar's axis and the mug's handle (counter-clockwise from +x, seen from above).
struct SynthObject {
  SynthShape shape = SynthShape::kBox;
  Eigen::Vector2d center{0, 0};
  double yaw = 0;
  double half_length = 0;  // box: along yaw; bar: along its axis
  double half_width = 0;   // box: across yaw
  double radius = 0;       // cylinder, bar, mug (outer)
  double inner_radius = 0;  // mug
  double height = 0;       // box, cylinder, mug
  double floor = 0;        // mug: inside bottom height
  double handle_tube = 0;  // mug: handle tube radius
  double handle_reach = 0;  // mug: how far the handle loop sticks out of the wall
  double handle_low = 0, handle_high = 0;  // mug: heights where the handle meets the wall
  cv::Vec3d color{0.5, 0.5, 0.5};          // BGR in [0, 1]

  double top() const;               // highest point
  double footprint_radius() const;  // radius of a circle around `center` that holds the object
};

// A pinhole camera above the table looking down (optical axis tilted by `tilt` towards +y),
// placed so that the axis meets the table at the origin; image right = +x.
struct SynthCamera {
  int width = 640, height = 480;
  double fx = 585, fy = 585, cx = 319.5, cy = 239.5;
  double height_above_table = 0.65;
  double tilt = 0;                 // radians
  Eigen::Vector3d position() const;
  Eigen::Matrix3d rotation() const;  // columns: camera x (right), y (down), z (forward) in world
  Eigen::Vector2d project(const Eigen::Vector3d& world) const;  // (col, row)
  Eigen::Vector3d ray(double col, double row) const;            // unit direction in world
};

struct SynthScene {
  SynthCamera camera;
  std::vector<SynthObject> objects;
  cv::Vec3d table_color{0.85, 0.85, 0.85};  // BGR
  Eigen::Vector3d light{0.3, -0.3, 0.9};    // unit, towards the light
  uint64_t texture_seed = 0;
};

struct SynthOptions {
  int min_objects = 1, max_objects = 2;
  double gripper_max_opening = 0.09;  // metres
  double min_camera_height = 0.60, max_camera_height = 0.70;
  double max_tilt_deg = 10;
  double depth_noise = 0.0005;  // metres, per pixel
  double table_bump = 0.0015;   // metres, low-frequency table height noise
};

struct SynthRender {
  cv::Mat bgr;        // [H, W] CV_8UC3
  cv::Mat depth;      // [H, W] CV_32F, distance from the camera centre in metres (as Cornell's |p| / 1000)
  cv::Mat object_id;  // [H, W] CV_32S, index into scene.objects, -1 = table
};

struct SynthSample {
  SynthScene scene;
  SynthRender render;
  std::vector<GraspRect> positive, negative;  // image coordinates, Cornell corner order
};

SynthScene sample_scene(uint64_t seed, const SynthOptions& options = {});
SynthRender render_scene(const SynthScene& scene, uint64_t noise_seed, const SynthOptions& options = {});

// Antipodal grasps consistent with the geometry: the opening spans the object's slice plus a
// clearance and fits the gripper, both jaws can descend next to the object without touching
// anything, and no other object is between them. Negatives: too narrow (jaws on the object),
// beside the object (nothing between the jaws) and along an axis too long for the gripper.
void make_synth_grasps(SynthSample& sample, uint64_t seed, const SynthOptions& options = {});

// Scene, render and grasps of image `index` of the stream `seed`: independent of other indices.
SynthSample generate_synth_sample(uint64_t seed, int index, const SynthOptions& options = {});

}  // namespace grasp::data
