// ginnet.load and ginnet.Model: a grasp model from a checkpoint, its predict (app::predict_and_plan, the
// frame path of `grasp predict`), its raw forward (as `grasp forward`) and its description (`grasp info`).
#include <memory>
#include <mutex>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>
#include <pybind11/stl.h>

#include "app/frame_settings.h"
#include "app/predict_plan.h"
#include "autograd/grad_mode.h"
#include "common/check.h"
#include "eval/checkpoint_info.h"
#include "nn/checkpoint.h"
#include "nn/info.h"
#include "python/arrays.h"
#include "python/bindings.h"
#include "python/model.h"
#include "robot/camera.h"
#include "robot/grasp_plan.h"
#include "robot/robot_model.h"

namespace py = pybind11;

namespace grasp::python {
namespace {

const char* channels_text(int c) { return c == 1 ? "depth" : c == 3 ? "RGB" : "RGB-D, depth first"; }

std::shared_ptr<Model> load(const std::filesystem::path& file) {
  const std::string path = file.string();
  require_file(path, "load");
  auto m = std::make_shared<Model>();
  m->path = path;
  {
    py::gil_scoped_release nogil;
    m->net = nn::load_model(path);
    m->net->eval();
  }
  return m;
}

// The frame settings of predict / predict_and_plan, named as Python's keyword arguments.
app::FrameOptions frame_options(int top_k, const std::string& crop, int crop_size, double scale, double threshold,
                                int min_distance, double min_valid_depth, bool smooth_angle) {
  app::FrameSettings s;
  s.crop = crop;
  s.top_k = top_k;
  s.min_distance = min_distance;
  s.crop_size = crop_size;
  s.threshold = threshold;
  s.min_valid_depth = min_valid_depth;
  s.scale = scale;
  s.smooth_angle = smooth_angle;
  return app::frame_options(s, {"crop", "top_k", "min_distance", "scale"});
}

// One frame through app::predict_and_plan (with a planner when given); its warnings as UserWarnings.
app::FrameResult run_frame(Model& m, const py::array& rgb, const py::object& depth, bool bgr,
                           const app::FrameOptions& options, const app::FramePlanner* planner) {
  app::Frame frame;
  frame.rgb = rgb_from_array(rgb, bgr, "rgb");
  if (!depth.is_none()) {
    GRASP_CHECK(py::isinstance<py::array>(depth), "depth: expected a numpy array or None, got ",
                std::string(py::str(py::type::of(depth))));
    frame.depth_m = depth_from_array(depth.cast<py::array>(), "depth");
    // The planner reads the depth unchanged, in units of the camera's depth_scale (as grasp predict --robot).
    if (planner) frame.plan_depth = raw_depth_from_array(depth.cast<py::array>(), "depth", "depth array");
  }
  app::FrameResult r;
  {
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(m.mu);
    const kernels::ThreadConvPrecision precision(m.precision);
    r = app::predict_and_plan(*m.net, std::move(frame), options, planner);
  }
  for (const std::string& w : r.warnings)  // what depth repair changed, as `grasp predict` warns on stderr
    if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1) < 0) throw py::error_already_set();
  return r;
}

py::list grasp_list(const std::vector<Grasp>& grasps) {
  py::list out;
  for (const Grasp& g : grasps) out.append(py::cast(g));
  return out;
}

py::list predict(Model& m, const py::array& rgb, const py::object& depth, int top_k, bool bgr, const std::string& crop,
                 int crop_size, double scale, double threshold, int min_distance, double min_valid_depth,
                 bool smooth_angle) {
  const app::FrameOptions options =
      frame_options(top_k, crop, crop_size, scale, threshold, min_distance, min_valid_depth, smooth_angle);
  return grasp_list(run_frame(m, rgb, depth, bgr, options, nullptr).predict.grasps);
}

py::dict predict_and_plan(Model& m, const py::array& rgb, const py::array& depth, const robot::RobotModel& robot_model,
                          const robot::Camera& camera, int candidates, int top_k, bool bgr, const std::string& crop,
                          int crop_size, double scale, double threshold, int min_distance, double min_valid_depth,
                          bool smooth_angle, double pregrasp_m, double depth_offset_m, int window_px, double budget_ms,
                          const py::object& seed) {
  const app::FrameOptions options =
      frame_options(top_k, crop, crop_size, scale, threshold, min_distance, min_valid_depth, smooth_angle);
  GRASP_CHECK(candidates >= 1, "candidates: expected at least 1, got ", candidates);
  const app::FramePlanner planner{robot_model, camera,
                                  plan_options(robot_model, pregrasp_m, depth_offset_m, window_px, budget_ms, seed),
                                  candidates};
  const app::FrameResult r = run_frame(m, rgb, depth, bgr, options, &planner);
  const py::object loads = py::module_::import("json").attr("loads");
  py::dict out;  // the keys of grasp predict --robot --json
  out["grasps"] = grasp_list(r.predict.grasps);
  out["plan"] = r.planned ? loads(robot::to_json(r.plan).dump()) : py::object(py::none());
  out["plan_rank"] = r.planned_rank > 0 ? py::object(py::int_(r.planned_rank)) : py::object(py::none());
  out["planned_grasp"] = r.planned_rank > 0 ? py::cast(r.planned_grasp) : py::object(py::none());
  py::list refused;
  for (const app::RefusedGrasp& f : r.refused) {
    py::dict d;
    d["rank"] = f.rank;
    d["status"] = robot::to_string(f.status);
    d["reason"] = f.reason;
    d["object_width_m"] = f.object_width_m;
    d["grasp"] = py::cast(f.grasp);
    refused.append(d);
  }
  out["refused"] = refused;
  return out;
}

py::dict forward(Model& m, const py::array& x) {
  const int c = m.net->config.input_channels;
  GRASP_CHECK(py::isinstance<py::array_t<float>>(x) && (x.ndim() == 4 || x.ndim() == 3) && x.shape(x.ndim() - 3) == c,
              "x: expected a float32 array N x ", c, " x H x W (or ", c, " x H x W; ", channels_text(c), ") for ",
              m.net->config.arch, ", got a ", describe(x));
  const bool batched = x.ndim() == 4;
  ag::Tensor in = tensor_from_array(x);
  if (!batched) in = in.reshape({1, in.size(0), in.size(1), in.size(2)});
  nn::GraspOutput y;
  {
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(m.mu);
    const kernels::ThreadConvPrecision precision(m.precision);
    ag::NoGradGuard no_grad;
    y = m.net->forward(in);
  }
  py::dict out;
  for (const auto& [name, t] : {std::pair{"pos", y.pos}, {"cos", y.cos}, {"sin", y.sin}, {"width", y.width}}) {
    std::vector<py::ssize_t> shape{py::ssize_t(t.size(2)), py::ssize_t(t.size(3))};
    if (batched) shape.insert(shape.begin(), py::ssize_t(t.size(0)));
    out[name] = array_view(t, shape);  // [N, 1, H, W] seen as [N, H, W], as grasp forward writes it
  }
  return out;
}

py::object info(Model& m, bool text) {
  nn::InfoOptions o;
  o.checkpoint = m.path;
  std::string s;
  {
    py::gil_scoped_release nogil;
    const nn::ModelInfo info = nn::model_info(o);
    const eval::CheckpointInfo meta = eval::checkpoint_info(m.path, info.arch, int(info.input_shape[1]));
    if (text) {
      s = eval::format_checkpoint_info(meta) + nn::format_table(info);
    } else {  // grasp info --checkpoint --json
      nlohmann::json j = nlohmann::json::parse(nn::format_json(info));
      j["checkpoint"] = eval::checkpoint_info_json(meta);
      s = j.dump();
    }
  }
  if (text) return py::str(s);
  return py::module_::import("json").attr("loads")(s);
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<Model, std::shared_ptr<Model>>(
      m, "Model",
      "A grasp model (GI-NNet, GR-ConvNet, GG-CNN, RGI-NNet) loaded by ginnet.load, in eval mode. Calls on one "
      "Model run one at a time; the GIL is released while the engine works, so other Python threads (and other "
      "Models) run meanwhile.")
      .def_property_readonly("arch", [](const Model& x) { return x.net->config.arch; },
                             "Architecture: ginnet, grconvnet, ggcnn or rginnet")
      .def_property_readonly("input_channels", [](const Model& x) { return x.net->config.input_channels; },
                             "1 (depth), 3 (RGB) or 4 (RGB-D, depth first)")
      .def_property_readonly("channel_size", [](const Model& x) { return x.net->config.channel_size; },
                             "Base channel count")
      .def_property_readonly("path", [](const Model& x) { return x.path; }, "The checkpoint it was loaded from")
      .def_property(
          "precision", [](const Model& x) { return std::string(kernels::conv_precision_name(x.precision)); },
          [](Model& x, const std::string& name) {
            const kernels::ConvPrecision p = kernels::conv_precision_from_name(name, "precision");
            { const kernels::ThreadConvPrecision check(p); }  // bf16 without AVX512_BF16: ValueError now
            x.precision = p;
          },
          "Convolution arithmetic of this model's calls: 'fp32' (default) or 'bf16' (bfloat16 products, float32 "
          "sums; needs AVX512_BF16), as grasp --precision; other models and threads are not affected")
      .def("predict", &predict, py::arg("rgb"), py::arg("depth") = py::none(), py::arg("top_k") = 1, py::kw_only(),
           py::arg("bgr") = false, py::arg("crop") = "tiles", py::arg("crop_size") = 224, py::arg("scale") = 1.0,
           py::arg("threshold") = 0.2, py::arg("min_distance") = 20,
           py::arg("min_valid_depth") = data::kDefaultMinValidDepth, py::arg("smooth_angle") = false,
           "The strongest grasps (at most top_k, strongest first) on one frame, in full-image pixels: the same\n"
           "as `grasp predict --json` with the same options.\n\n"
           "rgb: H x W x 3 uint8, RGB order (bgr=True for cv2.imread's BGR); any strides (non-contiguous arrays\n"
           "  are copied). depth: H x W float32 metres or uint16 millimetres (0 = no return), or None for an\n"
           "  RGB-only model (input_channels 3); missing pixels are filled (a UserWarning says so).\n"
           "crop: 'tiles' (overlapping crop_size tiles: the object anywhere), 'whole', 'center' or 'x,y'.\n"
           "scale: resize the frame by this first. threshold: quality peak threshold (strict).\n"
           "min_distance: peak window half-size and border (px). Returns a list of ginnet.Grasp.")
      .def("predict_and_plan", &predict_and_plan, py::arg("rgb"), py::arg("depth"), py::arg("robot"),
           py::arg("camera"), py::kw_only(), py::arg("candidates") = 5, py::arg("top_k") = 1, py::arg("bgr") = false,
           py::arg("crop") = "tiles", py::arg("crop_size") = 224, py::arg("scale") = 1.0, py::arg("threshold") = 0.2,
           py::arg("min_distance") = 20, py::arg("min_valid_depth") = data::kDefaultMinValidDepth,
           py::arg("smooth_angle") = false, py::arg("pregrasp_m") = 0.10, py::arg("depth_offset_m") = 0.0,
           py::arg("window_px") = 5, py::arg("budget_ms") = 5.0, py::arg("seed") = py::none(),
           "predict, then the best grasp the arm can execute, as `grasp predict --robot --camera --json`: the\n"
           "`candidates` strongest grasps are planned in quality order until one is executable. depth is read\n"
           "by the network as in predict and by the planner unchanged, times the camera's depth_scale. A dict:\n"
           "grasps (top_k), plan (the grasp plan dict of the executed grasp, or of the strongest when none is;\n"
           "None without detections), plan_rank (1-based, None when none is executable), planned_grasp, and\n"
           "refused (the stronger grasps the arm cannot execute: rank, status, reason, object_width_m, grasp).")
      .def("forward", &forward, py::arg("x"),
           "The raw network on x, an N x C x H x W float32 array (or C x H x W), C = input_channels (RGB-D: depth\n"
           "first), normalised as the data pipeline does: a dict of 'pos', 'cos', 'sin', 'width' float32 arrays\n"
           "N x H x W (or H x W), bit for bit what `grasp forward` writes. x is copied into the engine once (any\n"
           "strides); the results are views of the engine's output buffers (no copy), kept alive by the arrays.")
      .def("info", &info, py::arg("text") = false,
           "What `grasp info --checkpoint` says: a dict as its --json (layers, parameter counts, and under\n"
           "'checkpoint' the source, epoch, split and expected input), or with text=True its table.")
      .def("__repr__", [](const Model& x) {
        return str_cat("<ginnet.Model ", x.net->config.arch, ", ", x.net->config.input_channels, " input channels (",
                       channels_text(x.net->config.input_channels), "), ", kernels::conv_precision_name(x.precision),
                       ", from '", x.path, "'>");
      });
  m.def("load", &load, py::arg("path"),
        "A grasp model from a checkpoint: a safetensors file written by grasp (train, export, import-torch) or a\n"
        "PyTorch file (torch.save zip or legacy), read without Python's torch. The architecture comes from the\n"
        "file's metadata, else from its parameter names. FileNotFoundError for a missing file, ValueError for\n"
        "one that is no grasp model (e.g. a VQ-VAE).");
}

}  // namespace grasp::python
