// ginnet.Robot, ginnet.Camera and ginnet.plan: the arm's FK / IK (robot/) and an image grasp planned into
// joint targets, as `grasp fk`, `grasp ik` and `grasp plan` do.
#include <array>
#include <memory>
#include <optional>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>
#include <pybind11/stl.h>

#include "app/predict_plan.h"
#include "common/check.h"
#include "python/arrays.h"
#include "python/bindings.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/ik_solver.h"
#include "robot/robot_model.h"

namespace py = pybind11;

namespace grasp::python {
namespace {

using robot::JointVector;
using robot::RobotModel;

py::array vector_array(const JointVector& q) {
  py::array_t<double> out(q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) out.mutable_at(i) = q[i];
  return out;
}

JointVector joints_from(const RobotModel& model, const py::object& q, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(q);
  GRASP_CHECK(a && a.ndim() == 1 && a.shape(0) == model.dof(), what, ": expected ", model.dof(),
              " joint values (rad) in the order ", str_cat(model.joint_names()), ", got ",
              a ? describe(a) : std::string(py::str(py::type::of(q))));
  JointVector v(model.dof());
  for (int i = 0; i < model.dof(); ++i) v[i] = a.at(i);
  return v;
}

py::array pose_array(const Eigen::Isometry3d& T) {
  py::array_t<double> out({4, 4});
  auto r = out.mutable_unchecked<2>();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r(i, j) = T.matrix()(i, j);
  return out;
}

Eigen::Isometry3d pose_from(const py::object& pose, const std::string& what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(pose);
  GRASP_CHECK(a && a.ndim() == 2 && a.shape(0) == 4 && a.shape(1) == 4, what,
              ": expected a 4 x 4 homogeneous transform (base frame, metres), got ",
              a ? describe(a) : std::string(py::str(py::type::of(pose))));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) T.matrix()(i, j) = a.at(i, j);
  return T;
}

py::object json_object(const nlohmann::ordered_json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

}  // namespace

robot::PlanOptions plan_options(const RobotModel& model, double pregrasp_m, double depth_offset_m, int window_px,
                                double budget_ms, const py::object& seed) {
  robot::PlanOptions opt;  // as cli::PlanArgs::plan_options
  opt.pregrasp_distance_m = pregrasp_m;
  opt.grasp_depth_offset_m = depth_offset_m;
  opt.depth_window_radius_px = window_px;
  opt.ik.time_budget_ms = budget_ms;
  if (!seed.is_none()) opt.seed = joints_from(model, seed, "seed");
  return opt;
}

void bind_robot(py::module_& m) {
  py::class_<RobotModel, std::shared_ptr<RobotModel>>(
      m, "Robot", "A serial arm from the project's robot YAML (configs/robots/baxter_left.yaml): FK and joint-limited IK.")
      .def(py::init([](const std::filesystem::path& file) {
             const std::string path = file.string();
             require_file(path, "Robot");
             return std::make_shared<RobotModel>(RobotModel::load(path));
           }),
           py::arg("path"))
      .def_property_readonly("name", &RobotModel::name)
      .def_property_readonly("dof", &RobotModel::dof)
      .def_property_readonly("joint_names", &RobotModel::joint_names)
      .def_property_readonly("base_frame", &RobotModel::base_frame)
      .def_property_readonly("tool_frame", &RobotModel::tool_frame)
      .def_property_readonly("lower", [](const RobotModel& r) { return vector_array(r.lower()); }, "Joint lower limits (rad)")
      .def_property_readonly("upper", [](const RobotModel& r) { return vector_array(r.upper()); }, "Joint upper limits (rad)")
      .def_property_readonly("neutral", [](const RobotModel& r) { return vector_array(r.neutral()); }, "Neutral pose (rad)")
      .def(
          "fk",
          [](const RobotModel& r, const py::object& q, const std::string& frame) {
            return pose_array(r.fk(joints_from(r, q, "q"), frame.empty() ? r.tool_frame() : frame));
          },
          py::arg("q"), py::arg("frame") = "",
          "The pose of `frame` (default: the tool frame) in the base frame for joint values q (rad, YAML order): "
          "a 4 x 4 homogeneous transform, as `grasp fk`.")
      .def(
          "ik",
          [](const RobotModel& r, const py::object& pose, const py::object& seed, const std::string& frame,
             double budget_ms, double tolerance) {
            const Eigen::Isometry3d target = pose_from(pose, "pose");
            const JointVector s = seed.is_none() ? r.neutral() : joints_from(r, seed, "seed");
            robot::IkOptions opt;
            opt.time_budget_ms = budget_ms;
            opt.position_tolerance_m = tolerance;
            opt.orientation_tolerance_rad = tolerance;
            robot::IkResult res;
            {
              py::gil_scoped_release nogil;
              robot::IkSolver solver(r, frame.empty() ? r.tool_frame() : frame, opt);
              res = solver.solve(target, s);
            }
            py::dict out;
            out["success"] = res.success && r.within_limits(res.q);
            out["q"] = vector_array(res.q);
            out["position_error_m"] = res.position_error_m;
            out["orientation_error_rad"] = res.orientation_error_rad;
            out["iterations"] = res.iterations;
            out["restarts"] = res.restarts;
            out["time_ms"] = res.time_ms;
            return out;
          },
          py::arg("pose"), py::arg("seed") = py::none(), py::arg("frame") = "", py::arg("budget_ms") = 5.0,
          py::arg("tolerance") = 1e-5,
          "Joint values placing `frame` (default: the tool frame) at `pose` (4 x 4, base frame) within the joint "
          "limits, as `grasp ik`: a dict {success, q (the best found, always within the limits), position_error_m, "
          "orientation_error_rad, iterations, restarts, time_ms}. Seed: the YAML's neutral pose by default.")
      .def("__repr__", [](const RobotModel& r) {
        return str_cat("<ginnet.Robot ", r.name(), ", ", r.dof(), " joints, from '", r.source(), "'>");
      });

  py::class_<robot::Camera>(m, "Camera",
                            "A camera from the project's camera YAML: intrinsics, depth_scale and T_base_camera.")
      .def(py::init([](const std::filesystem::path& file) {
             const std::string path = file.string();
             require_file(path, "Camera");
             return robot::Camera::load(path);
           }),
           py::arg("path"))
      .def_readonly("name", &robot::Camera::name)
      .def_readonly("width", &robot::Camera::width)
      .def_readonly("height", &robot::Camera::height)
      .def_readonly("fx", &robot::Camera::fx)
      .def_readonly("fy", &robot::Camera::fy)
      .def_readonly("cx", &robot::Camera::cx)
      .def_readonly("cy", &robot::Camera::cy)
      .def_readonly("depth_scale", &robot::Camera::depth_scale, "Metres per depth unit")
      .def_property_readonly("T_base_camera", [](const robot::Camera& c) { return pose_array(c.T_base_camera); },
                             "Camera frame -> base frame (4 x 4)")
      .def("__repr__", [](const robot::Camera& c) {
        return str_cat("<ginnet.Camera ", c.name, ", ", c.width, " x ", c.height, ", from '", c.source, "'>");
      });

  m.def(
      "plan",
      [](const Grasp& g, const py::array& depth, const robot::Camera& camera, const RobotModel& robot_model,
         double pregrasp_m, double depth_offset_m, int window_px, double budget_ms, const py::object& seed) {
        const robot::PlanOptions opt = plan_options(robot_model, pregrasp_m, depth_offset_m, window_px, budget_ms, seed);
        const cv::Mat d = raw_depth_from_array(
            depth, "depth", "float32, float64 or uint16 array (in units of the camera's depth_scale)");
        nlohmann::ordered_json j;
        {
          py::gil_scoped_release nogil;
          j = robot::to_json(robot::plan_grasp(robot_model, camera, d, app::image_grasp_of(g), opt));
        }
        return json_object(j);
      },
      py::arg("grasp"), py::arg("depth"), py::arg("camera"), py::arg("robot"), py::kw_only(),
      py::arg("pregrasp_m") = 0.10, py::arg("depth_offset_m") = 0.0, py::arg("window_px") = 5,
      py::arg("budget_ms") = 5.0, py::arg("seed") = py::none(),
      "An image grasp (a ginnet.Grasp: centre, angle, opening = length) planned for the arm on a depth image\n"
      "read unchanged (times the camera's depth_scale: Cornell's float32 metres, a RealSense's uint16): the dict\n"
      "`grasp plan --json` writes (status, success, reason, target_pose, gripper_opening_m, targets.pregrasp /\n"
      "targets.grasp with the joint targets). An unreachable grasp is a status, not an exception.");
}

}  // namespace grasp::python
