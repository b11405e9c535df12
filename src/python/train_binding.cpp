// ginnet.train: `grasp train` from Python (a config file or a dict, --set overrides as a dict), with a
// per-epoch callback that may stop the run, and Ctrl-C stopping it at the next step with the state saved.
#include <atomic>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "common/check.h"
#include "python/bindings.h"
#include "train/config.h"
#include "train/process_group.h"
#include "train/trainer.h"

namespace py = pybind11;

namespace grasp::python {
namespace {

// The callback side of a run: Python's on_epoch, Ctrl-C, and (verbose) the CLI's terminal lines.
// Called on the training thread without the GIL; takes it only to talk to Python.
class PythonObserver final : public train::RunObserver {
 public:
  PythonObserver(py::object on_epoch, bool verbose, std::atomic<bool>& stop)
      : on_epoch_(std::move(on_epoch)), stop_(stop) {
    if (verbose) terminal_.emplace(true);
  }
  ~PythonObserver() override {
    py::gil_scoped_acquire gil;  // the Python objects it holds go with the GIL
    on_epoch_ = py::object();
    pending_.reset();
  }

  void message(const std::string& line) override {
    if (terminal_) terminal_->message(line);
  }
  void step(const train::StepProgress& p) override {
    if (terminal_) terminal_->step(p);
    py::gil_scoped_acquire gil;
    if (!pending_ && PyErr_CheckSignals() != 0) keep(py::error_already_set());  // Ctrl-C: KeyboardInterrupt, after the save
  }
  bool epoch(const train::EpochReport& r) override {
    if (terminal_) terminal_->epoch(r);
    py::gil_scoped_acquire gil;
    if (pending_) return false;
    if (on_epoch_.is_none()) return true;
    try {
      py::dict metrics;
      for (const auto& [name, value] : r.row)
        if (name == "epoch" || name == "step") metrics[py::str(name)] = static_cast<long long>(value);
        else metrics[py::str(name)] = value;
      metrics["best"] = r.best;
      const py::object answer = on_epoch_(metrics);
      return answer.is_none() || answer.cast<bool>();  // False (or falsy, not None) stops the run here
    } catch (py::error_already_set& e) {
      keep(std::move(e));  // an exception in the callback stops the run and propagates
    } catch (const py::cast_error&) {
      PyErr_SetString(PyExc_TypeError, "ginnet.train: on_epoch must return None, True or False");
      keep(py::error_already_set());
    }
    return false;
  }

  // With the GIL: re-raises the Python error that stopped the run, if any.
  void raise_pending() {
    if (pending_) {
      py::error_already_set e = std::move(*pending_);
      pending_.reset();
      throw e;
    }
  }

 private:
  void keep(py::error_already_set&& error) {  // with the GIL
    pending_.emplace(std::move(error));
    stop_ = true;
  }
  py::object on_epoch_;
  std::atomic<bool>& stop_;
  std::optional<train::TerminalProgress> terminal_;
  std::optional<py::error_already_set> pending_;
};

// overrides {key: value} as --set key=value: strings as they are, every other value as JSON (a YAML subset).
std::vector<std::string> override_strings(const py::dict& overrides) {
  const py::object dumps = py::module_::import("json").attr("dumps");
  std::vector<std::string> sets;
  for (const auto& [k, v] : overrides) {
    GRASP_CHECK(py::isinstance<py::str>(k), "overrides: expected str keys such as 'train.epochs', got ",
                std::string(py::str(py::type::of(k))));
    const std::string value = py::isinstance<py::str>(v) ? v.cast<std::string>() : dumps(v).cast<std::string>();
    sets.push_back(k.cast<std::string>() + "=" + value);
  }
  return sets;
}

train::TrainConfig config_of(const py::object& config, const std::filesystem::path& out, bool resume,
                             const std::vector<std::string>& sets) {
  if (config.is_none()) {
    GRASP_CHECK(resume, "ginnet.train: give a config (a YAML path or a dict), or resume=True to continue ", out.string());
    const std::filesystem::path written = out / "config.yaml";
    require_file(written.string(), "ginnet.train(resume=True): the run's config.yaml");
    return train::load_config(written, sets);
  }
  if (py::isinstance<py::dict>(config)) {  // JSON is YAML; relative paths are relative to the working directory
    const std::string text = py::module_::import("json").attr("dumps")(config).cast<std::string>();
    return train::parse_config(text, "<config dict>", sets);
  }
  const auto path = config.cast<std::filesystem::path>();
  require_file(path.string(), "ginnet.train: config");
  return train::load_config(path, sets);
}

py::dict summary_dict(const train::RunSummary& s, const std::filesystem::path& out) {
  py::dict d;
  d["run"] = out.string();
  d["epochs_done"] = s.epochs_done;
  d["best_epoch"] = s.best_epoch >= 0 ? py::object(py::int_(s.best_epoch + 1)) : py::object(py::none());  // 1-based
  d["validated"] = s.validated;
  py::dict best;
  for (const auto& [k, v] : s.best_values) best[py::str(k)] = v;
  d["best_values"] = best;
  d["interrupted"] = s.interrupted;
  d["early_stopped"] = s.early_stopped;
  d["already_finished"] = s.already_finished;
  d["test_images"] = s.test_images;
  d["test_correct"] = s.test_correct >= 0 ? py::object(py::int_(s.test_correct)) : py::object(py::none());
  d["test_table"] = s.test_table;
  return d;
}

py::dict train_run(const py::object& config, const std::filesystem::path& out, const py::object& overrides, bool resume,
                   const py::object& on_epoch, bool verbose) {
  GRASP_CHECK(!out.empty(), "ginnet.train: out: expected a run directory, got ''");
  GRASP_CHECK(on_epoch.is_none() || PyCallable_Check(on_epoch.ptr()), "ginnet.train: on_epoch: expected a callable, got ",
              std::string(py::str(py::type::of(on_epoch))));
  GRASP_CHECK(overrides.is_none() || py::isinstance<py::dict>(overrides), "ginnet.train: overrides: expected a dict, got ",
              std::string(py::str(py::type::of(overrides))));
  const std::vector<std::string> sets = overrides.is_none() ? std::vector<std::string>{} : override_strings(overrides);
  const train::TrainConfig cfg = config_of(config, out, resume, sets);
  std::atomic<bool> stop{false};
  PythonObserver observer(on_epoch, verbose, stop);
  train::RunOptions o;
  o.run_dir = out;
  o.resume = resume;
  o.stop = &stop;
  o.observer = &observer;
  o.group = &train::ProcessGroup::single();  // one process: mpirun'd training is the CLI's
  train::RunSummary s;
  {
    py::gil_scoped_release nogil;
    s = train::run_training(cfg, o);
  }
  observer.raise_pending();
  return summary_dict(s, out);
}

}  // namespace

void bind_train(py::module_& m) {
  m.def("train", &train_run, py::arg("config"), py::arg("out"), py::arg("overrides") = py::none(), py::kw_only(),
        py::arg("resume") = false, py::arg("on_epoch") = py::none(), py::arg("verbose") = false,
        "Train as `grasp train CONFIG --out OUT --set key=value ...` does, into the run directory `out`\n"
        "(config.yaml, metrics.csv, checkpoints/{last,best}.safetensors, test_eval.json, ...; the same files).\n"
        "config: a YAML file's path, a dict of the same sections (its relative paths are relative to the working\n"
        "directory), or None with resume=True (the run's own config.yaml). overrides: {'train.epochs': 3, ...}.\n"
        "resume: continue the run in `out` from checkpoints/last.safetensors.\n"
        "on_epoch: called after each epoch (its checkpoints written) with a dict of metrics.csv's columns of that\n"
        "epoch (epoch 1-based, step, lr, loss, ..., val_accuracy, ..., images_per_s, seconds) and 'best'; return\n"
        "False to stop there (resumable with resume=True); an exception it raises stops the run the same way and\n"
        "propagates. Ctrl-C stops at the next step with the state saved, then raises KeyboardInterrupt.\n"
        "verbose: the CLI's progress lines on stderr. The GIL is released while the engine trains.\n"
        "Returns a dict: run, epochs_done, best_epoch (1-based), best_values, interrupted, early_stopped,\n"
        "already_finished, test_images, test_correct, test_table.");
}

}  // namespace grasp::python
