// One RGB-D frame through the network and the arm planner: the application path `grasp predict`
// (with --robot) and `grasp ros-node` share, from decoded images to grasps and joint targets. It
// sits above eval (the network) and robot (the arm), which do not know each other.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/grasp.h"
#include "data/depth_validity.h"
#include "eval/eval_run.h"
#include "eval/framing.h"
#include "nn/models/grasp_model.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace grasp::app {

// The planner's view of a detected grasp: centre x = column, y = row; angle; opening (Grasp::length).
robot::ImageGrasp image_grasp_of(const Grasp& g);

// A decoded frame. `rgb`: CV_8UC3 RGB. `depth_m`: CV_32FC1 metres, NaN where missing (what the
// network reads; may be empty for an RGB-only model that is not planned for). `plan_depth`: depth as
// the planner reads it, in units of the camera's depth_scale (a file read unchanged, or a message's
// pixels); empty when there is no plan. The names are for the messages (file paths, topic names).
struct Frame {
  cv::Mat rgb, depth_m, plan_depth;
  std::string rgb_name = "rgb", depth_name = "depth";
};

struct FrameOptions {
  eval::EvalOptions eval;                 // detection: top-k (num_peaks), min distance, threshold, smoothing
  eval::Framing framing;                  // how the frame is shown to the network (default: tiles)
  double min_valid_depth = data::kDefaultMinValidDepth;  // data::repair_depth's refusal threshold
};

// The arm side (`grasp plan`'s options). The answer is the best grasp the arm can execute: the
// `candidates` strongest detections are planned in quality order until one has an opening within
// the gripper's range at its measured depth and both joint targets reachable.
struct FramePlanner {
  const robot::RobotModel& robot;
  const robot::Camera& camera;
  robot::PlanOptions options;
  int candidates = 5;
};

// A stronger detection than the executed one that the arm cannot do, and why.
struct RefusedGrasp {
  int rank = 0;  // 1 = the strongest detection
  Grasp grasp;
  robot::PlanStatus status = robot::PlanStatus::kInvalidDepth;
  std::string reason;
  double object_width_m = 0;  // its opening at its measured depth (0 when the depth was invalid)
};

struct FrameResult {
  eval::PredictResult predict;              // grasps in full-image pixels, strongest first (options' top-k)
  std::string framing;                // how the network saw the frame (one line, see eval::predict_framed)
  std::vector<std::string> warnings;  // what decoding or depth repair changed (one line each)
  bool planned = false;               // a planner was given and a grasp found
  robot::PlanResult plan;             // when planned: the executed grasp's plan (none: the strongest's)
  int planned_rank = 0;               // 1-based detection rank of the executed grasp; 0 when none is executable
  Grasp planned_grasp;                // that grasp (full-image pixels)
  std::vector<RefusedGrasp> refused;  // the stronger detections the arm cannot execute, strongest first
  std::string plan_failure;           // "" when there is no planner or the plan is ok; else one line
  double prepare_ms = 0, plan_ms = 0;  // depth repair + crop checks; planning (the network: predict.forward_ms)
};

// Checks the sizes, repairs the network's depth (data::repair_depth; an RGB-only model reads none),
// frames it as options.framing says, runs the network and, with a planner, plans the best executable grasp. Throws
// grasp::Error for unusable input (sizes that differ, too little valid depth, a crop outside).
FrameResult predict_and_plan(nn::GraspModel& model, Frame frame, const FrameOptions& options,
                             const FramePlanner* planner = nullptr);

}  // namespace grasp::app
