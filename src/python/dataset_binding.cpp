// ginnet.Dataset and ginnet.evaluate: a dataset folder's samples as arrays (data::make_sample) and the
// accuracy `grasp eval` reports (eval::evaluate_model), per image.
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>
#include <pybind11/stl.h>

#include "common/check.h"
#include "data/open_dataset.h"
#include "data/sample.h"
#include "data/split.h"
#include "eval/eval_run.h"
#include "python/arrays.h"
#include "python/bindings.h"
#include "python/model.h"

namespace py = pybind11;

namespace grasp::python {
namespace {

struct Dataset {
  std::unique_ptr<data::Dataset> data;
  data::SampleOptions sample;
};

// Rectangles as an N x 4 x 2 float64 array of (x, y) = (column, row).
py::array rects_array(const std::vector<GraspRect>& rects) {
  py::array_t<double> out({py::ssize_t(rects.size()), py::ssize_t(4), py::ssize_t(2)});
  auto r = out.mutable_unchecked<3>();
  for (size_t i = 0; i < rects.size(); ++i)
    for (size_t k = 0; k < 4; ++k) {
      r(py::ssize_t(i), py::ssize_t(k), 0) = rects[i].pts[k].c;
      r(py::ssize_t(i), py::ssize_t(k), 1) = rects[i].pts[k].r;
    }
  return out;
}

size_t index_of(const Dataset& d, const py::object& key) {
  if (py::isinstance<py::str>(key)) return d.data->index_of(key.cast<std::string>());
  GRASP_CHECK(py::isinstance<py::int_>(key), "Dataset: expected an int index or a str id, got ",
              std::string(py::str(py::type::of(key))));
  const auto n = static_cast<long long>(d.data->size());
  long long i = key.cast<long long>();
  if (i < 0) i += n;
  if (i < 0 || i >= n) throw py::index_error(str_cat("Dataset index ", key.cast<long long>(), " out of range for ", n, " images"));
  return size_t(i);
}

py::dict sample_dict(const Dataset& d, size_t index) {
  auto* s = new data::Sample;  // the arrays view its buffers; the capsule frees it with the last of them
  py::capsule keep(s, [](void* p) { delete static_cast<data::Sample*>(p); });
  {
    py::gil_scoped_release nogil;
    *s = data::make_sample(*d.data, index, {}, d.sample);
  }
  const py::ssize_t S = s->size, C = s->channels;
  py::dict out;
  out["id"] = s->id;
  out["input"] = py::array_t<float>({C, S, S}, s->input.data(), keep);
  py::dict target;
  const char* names[] = {"pos", "cos", "sin", "width"};  // pos, cos 2θ, sin 2θ, width / (size / 2)
  for (py::ssize_t k = 0; k < 4; ++k) target[names[k]] = py::array_t<float>({S, S}, s->target.data() + k * S * S, keep);
  out["target"] = target;
  out["rects"] = rects_array(s->gt);
  out["rgb"] = array_copy(s->rgb);
  out["crop_top_left"] = py::make_tuple(s->crop_top, s->crop_left);
  return out;
}

// Thrown through the engine when a Python error is pending in this thread (Ctrl-C, or raised by a
// callback); turned back into that error once the GIL is held again.
struct PythonErrorPending {};

py::object evaluate(Model& m, Dataset& d, const std::string& split, int top_k, double iou, int batch_size,
                    double threshold, int min_distance, bool smooth_angle, const std::string& label,
                    const py::object& progress) {
  GRASP_CHECK(top_k >= 1, "top_k: expected at least 1, got ", top_k);
  GRASP_CHECK(iou > 0 && iou < 1, "iou: expected a threshold in (0, 1), got ", iou);
  GRASP_CHECK(batch_size >= 1, "batch_size: expected at least 1, got ", batch_size);
  GRASP_CHECK(min_distance >= 1, "min_distance: expected at least 1 pixel, got ", min_distance);
  const data::Split s = data::make_split(d.data->ids(), split);
  GRASP_CHECK(!s.test.empty(), "split ", split, ": expected at least one test image among ", d.data->size(), ", got none");
  eval::EvalRunOptions run;  // as grasp eval sets it from its flags
  run.split = split;
  run.batch_size = batch_size;
  run.eval.detect.peaks.num_peaks = top_k;
  run.eval.detect.peaks.min_distance = min_distance;
  run.eval.detect.peaks.threshold_abs = threshold;
  run.eval.metric.iou_threshold = iou;
  run.eval.post.smooth_cos_sin = smooth_angle;
  const std::filesystem::path p(m.path);
  run.label = !label.empty() ? label : p.extension() == ".safetensors" ? p.stem().string() : p.filename().string();
  // After each image, with the GIL: Ctrl-C stops the run (KeyboardInterrupt), then the progress callback.
  const auto on_image = [&](const eval::EvalImageEvent& e) {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw PythonErrorPending{};
    if (progress.is_none()) return;
    try {
      py::dict event;
      event["position"] = e.position;
      event["total"] = e.total;
      event["id"] = e.result.id;
      event["success"] = e.result.success;
      event["max_iou"] = e.result.max_iou;
      event["correct_so_far"] = e.correct_so_far;
      progress(event);
    } catch (py::error_already_set& err) {
      err.restore();
      throw PythonErrorPending{};
    }
  };
  std::string text;
  try {
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(m.mu);
    const kernels::ThreadConvPrecision precision(m.precision);
    text = eval::to_json(eval::evaluate_model(*m.net, *d.data, s.test, run, on_image)).dump();
  } catch (const PythonErrorPending&) {
    throw py::error_already_set();
  }
  return py::module_::import("json").attr("loads")(text);
}

}  // namespace

void bind_dataset(py::module_& m) {
  py::class_<Dataset, std::shared_ptr<Dataset>>(
      m, "Dataset",
      "A grasp dataset folder (Cornell, synthetic in Cornell's layout, Jacquard) as grasp eval and train read it.\n"
      "d[i] (an int or an id such as 'pcd0100') is the network sample without augmentation: a dict of 'id',\n"
      "'input' (C x S x S float32, depth first), 'target' (pos, cos, sin, width: S x S float32 maps; cos/sin of\n"
      "twice the angle, width / (S / 2)), 'rects' (N x 4 x 2 GT corners, (x, y) crop pixels), 'rgb' (S x S x 3\n"
      "uint8 crop) and 'crop_top_left'. input and target view the sample's buffers (no copy).")
      .def(py::init([](const std::filesystem::path& root, const std::string& kind, const std::string& channels, int output_size,
                       double min_valid_depth) {
             data::DatasetSpec spec;
             spec.root = root;
             spec.kind = kind;
             spec.min_valid_depth = min_valid_depth;
             auto d = std::make_shared<Dataset>();
             d->sample.channels = data::parse_input_channels(channels);
             GRASP_CHECK(output_size >= 32 && output_size % 32 == 0, "output_size: expected a multiple of 32, got ", output_size);
             d->sample.output_size = output_size;
             {
               py::gil_scoped_release nogil;
               d->data = data::open_dataset(spec);
             }
             return d;
           }),
           py::arg("root"), py::arg("kind") = "auto", py::arg("channels") = "rgbd", py::arg("output_size") = 224,
           py::arg("min_valid_depth") = data::kDefaultMinValidDepth,
           "root: the folder; kind: cornell, synthetic, jacquard or auto (from the layout); channels: rgbd, rgb or "
           "depth (of the samples' input); min_valid_depth: refuse images with less valid depth (0 for RGB only).")
      .def("__len__", [](const Dataset& d) { return d.data->size(); })
      .def("__getitem__", [](const Dataset& d, const py::object& key) { return sample_dict(d, index_of(d, key)); })
      .def_property_readonly("ids", [](const Dataset& d) { return d.data->ids(); })
      .def_property_readonly("name", [](const Dataset& d) { return d.data->name(); })
      .def_property_readonly("root", [](const Dataset& d) { return d.data->root().string(); })
      .def(
          "rects", [](const Dataset& d, const py::object& key) { return rects_array(d.data->rects(index_of(d, key))); },
          py::arg("key"), "Image key's positive GT rectangles in source pixels: N x 4 x 2 (x, y)")
      .def("__repr__", [](const Dataset& d) {
        return str_cat("<ginnet.Dataset ", d.data->name(), ", ", d.data->size(), " images, '", d.data->root().string(), "'>");
      });

  m.def("evaluate", &evaluate, py::arg("model"), py::arg("dataset"), py::arg("split") = "all", py::kw_only(),
        py::arg("top_k") = 1, py::arg("iou") = 0.25, py::arg("batch_size") = 8, py::arg("threshold") = 0.2,
        py::arg("min_distance") = 20, py::arg("smooth_angle") = false, py::arg("label") = "",
        py::arg("progress") = py::none(),
        "The accuracy of `model` on the test images of `split` (all, seq:F, shuffle:F:SEED, fold:K/N, ids:FILE)\n"
        "with the rectangle metric, as `grasp eval --json` writes it: a dict of checkpoint (label, default the\n"
        "file's stem), dataset, split, images, correct, accuracy, timing and per_image decisions.\n"
        "progress: called after each image with a dict {position, total, id, success, max_iou, correct_so_far};\n"
        "an exception it raises, or Ctrl-C (KeyboardInterrupt), stops the run and propagates.");
}

}  // namespace grasp::python
