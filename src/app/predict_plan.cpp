// The shared frame path: size checks, depth repair, crop, network, best grasp → arm plan.
#include "app/predict_plan.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>

#include "common/check.h"

namespace grasp::app {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

robot::ImageGrasp image_grasp_of(const Grasp& g) { return {g.center.c, g.center.r, g.angle, g.length}; }

FrameResult predict_and_plan(nn::GraspModel& model, Frame frame, const FrameOptions& options,
                             const FramePlanner* planner) {
  const auto t0 = std::chrono::steady_clock::now();
  GRASP_CHECK(!frame.rgb.empty() && frame.rgb.type() == CV_8UC3, frame.rgb_name,
              ": expected an 8-bit 3-channel RGB image, got ", frame.rgb.empty() ? "an empty one" : "another type");
  GRASP_CHECK(frame.depth_m.empty() || frame.rgb.size() == frame.depth_m.size(), frame.rgb_name, " and ",
              frame.depth_name, ": expected the same size, got ", frame.rgb.cols, " x ", frame.rgb.rows, " and ",
              frame.depth_m.cols, " x ", frame.depth_m.rows);
  GRASP_CHECK(!planner || !frame.plan_depth.empty(), "plan: planning the 3-D grasp needs depth, got none");
  FrameResult out;
  if (model.config.input_channels == 3) {
    frame.depth_m = cv::Mat();  // an RGB-only network reads no depth (the plan reads plan_depth)
  } else {
    GRASP_CHECK(!frame.depth_m.empty(), frame.depth_name, ": model '", model.config.arch, "' takes ",
                model.config.input_channels, " input channels (", model.config.input_channels == 1 ? "depth" : "RGB-D",
                "), so it needs a depth image; got none");
    const std::string note = data::repair_depth(frame.depth_m, frame.depth_name, options.min_valid_depth);
    if (!note.empty()) out.warnings.push_back(note);
  }
  out.prepare_ms = ms_since(t0);

  // With a planner, more detections than the top-k shown: the executable one may rank lower.
  eval::EvalOptions detect = options.eval;
  const int top_k = options.eval.detect.peaks.num_peaks;
  if (planner) detect.detect.peaks.num_peaks = std::max(top_k, planner->candidates);
  try {
    out.predict = eval::predict_framed(model, frame.rgb, frame.depth_m, options.framing, detect, &out.framing);
  } catch (const RuntimeFailure&) {
    throw;
  } catch (const Error& e) {  // a frame that cannot be framed so: name the image
    throw Error(str_cat(frame.rgb_name, ": ", e.what()));
  }
  const std::vector<Grasp> candidates = out.predict.grasps;
  if (static_cast<int>(out.predict.grasps.size()) > top_k) out.predict.grasps.resize(static_cast<size_t>(top_k));

  if (planner && !candidates.empty()) {
    const auto t1 = std::chrono::steady_clock::now();
    out.planned = true;
    const size_t planned = std::min(candidates.size(), static_cast<size_t>(std::max(planner->candidates, 1)));
    for (size_t i = 0; i < planned; ++i) {
      robot::PlanResult r =
          robot::plan_grasp(planner->robot, planner->camera, frame.plan_depth, image_grasp_of(candidates[i]), planner->options);
      if (r.ok()) {
        out.plan = std::move(r);
        out.planned_rank = static_cast<int>(i) + 1;
        out.planned_grasp = candidates[i];
        break;
      }
      if (i == 0) out.plan = r;  // none executable: the strongest detection's plan is reported
      out.refused.push_back({static_cast<int>(i) + 1, candidates[i], r.status, r.reason, r.object_width_m});
    }
    if (out.planned_rank == 0) {
      std::map<std::string, int> counts;
      for (const auto& f : out.refused) ++counts[robot::to_string(f.status)];
      std::string why;
      for (const auto& [status, n] : counts) why += str_cat(why.empty() ? "" : ", ", n, " ", status);
      out.plan_failure = str_cat("none of the ", planned, " strongest grasps can be executed (", why,
                                 "); the strongest: ", out.refused.front().reason);
    }
    out.plan_ms = ms_since(t1);
  } else if (planner) {
    out.plan_failure = "no grasp to plan (no quality peak above the threshold)";
  }
  return out;
}

}  // namespace grasp::app
