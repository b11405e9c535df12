// The parts of the _ginnet extension, each registered on the module by one function (module.cpp).
#pragma once
#include <string>

#include <pybind11/pybind11.h>

#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace grasp::python {

void bind_errors(pybind11::module_& m);  // grasp::Error -> ValueError, RuntimeFailure -> RuntimeError
void bind_grasp(pybind11::module_& m);   // ginnet.Grasp
void bind_images(pybind11::module_& m);  // ginnet.read_rgb / read_depth: the CLI's decoding
void bind_model(pybind11::module_& m);   // ginnet.load, ginnet.Model (predict, forward, info)
void bind_robot(pybind11::module_& m);   // ginnet.Robot, ginnet.Camera, ginnet.plan
void bind_dataset(pybind11::module_& m);  // ginnet.Dataset, ginnet.evaluate (after bind_model)
void bind_train(pybind11::module_& m);    // ginnet.train: grasp train with callbacks

// `grasp plan`'s --pregrasp-m, --depth-offset-m, --window-px, --budget-ms and --seed (None: the neutral pose)
// as the planner's options (ginnet.plan, Model.predict_and_plan).
robot::PlanOptions plan_options(const robot::RobotModel& model, double pregrasp_m, double depth_offset_m, int window_px,
                                double budget_ms, const pybind11::object& seed);

// Raises FileNotFoundError ("what: expected an existing file, got 'path'", with a "did you mean") unless
// `path` is a regular file.
void require_file(const std::string& path, const std::string& what);

}  // namespace grasp::python
