// `grasp bench --onnx`: our forward, OpenCV DNN on the exported graph, and ONNX Runtime (node) on it, timed alike.
#include "bench/onnx_bench.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <random>
#include <sstream>

#include "autograd/grad_mode.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "nn/models/factory.h"
#include "interop/onnx_export.h"
#include "bench/speed_bench.h"

namespace grasp::bench {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double median_ms(const OnnxBenchOptions& o, const char* what, int batch, const std::function<void()>& once) {
  std::fprintf(stderr, "bench: %s batch %d (%d warm-up + %d timed)", what, batch, o.warmup, o.repeats);
  for (int i = 0; i < o.warmup; ++i) once();
  std::vector<double> ms;
  for (int i = 0; i < o.repeats; ++i) {
    const auto t0 = Clock::now();
    once();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    std::fprintf(stderr, " %.1fms", ms.back());
  }
  std::fprintf(stderr, "\n");
  std::sort(ms.begin(), ms.end());
  return ms.size() % 2 ? ms[ms.size() / 2] : 0.5 * (ms[ms.size() / 2 - 1] + ms[ms.size() / 2]);
}

fs::path beside_binary(const char* name) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path(name) : exe.parent_path() / name;
}

std::string pick(const std::string& given, const char* env, const char* default_name) {
  if (!given.empty()) return given;
  if (const char* v = std::getenv(env)) return v;
  return beside_binary(default_name).string();
}

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The median ms of ONNX Runtime on `model` and `input` through node; -1 and a note when unavailable.
double ort_median_ms(const OnnxBenchOptions& o, const std::string& script, const std::string& modules,
                     const fs::path& dir, const std::string& dims, OnnxBenchResult& r) {
  if (std::system("command -v node > /dev/null 2>&1") != 0) {
    r.ort_note = "node is not installed";
    return -1;
  }
  if (!fs::exists(fs::path(modules) / "onnxruntime-node" / "package.json") || !fs::exists(script)) {
    r.ort_note = "onnxruntime-node or ort_run.js not found (" + modules + ", " + script + "; scripts/setup.sh installs them)";
    return -1;
  }
  const fs::path out = dir / "ort.json";
  const std::string cmd = "NODE_PATH=" + quoted(modules) + " node " + quoted(script) + " " + quoted((dir / "model.onnx").string()) +
                          " " + quoted((dir / "x.f32").string()) + " " + dims + " time " + std::to_string(o.warmup) + " " +
                          std::to_string(o.repeats) + " " + std::to_string(o.threads) + " > " + quoted(out.string());
  std::fprintf(stderr, "bench: onnxruntime batch %s (node, %d warm-up + %d timed)\n", dims.substr(0, dims.find(',')).c_str(),
               o.warmup, o.repeats);
  const int status = std::system(cmd.c_str());
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  GRASP_RUNTIME_CHECK(status == 0, "bench --onnx: ONNX Runtime failed (", cmd, "): ", text.str());
  const nlohmann::json j = nlohmann::json::parse(text.str());
  r.ort_version = j.value("ort_version", "");
  return j.at("median_ms").get<double>();
}

}  // namespace

OnnxBenchResult run_onnx_bench(const OnnxBenchOptions& o) {
  GRASP_CHECK(!o.batches.empty(), "bench --onnx: expected at least one batch size");
  for (int b : o.batches) GRASP_CHECK(b >= 1, "bench --onnx: batch sizes must be >= 1, got ", b);
  GRASP_CHECK(o.size >= 16 && o.size % 4 == 0, "bench --onnx: --size must be a multiple of 4 and >= 16, got ", o.size);
  GRASP_CHECK(o.warmup >= 0 && o.repeats >= 1, "bench --onnx: need --warmup >= 0 and --repeats >= 1");
  GRASP_CHECK(o.threads >= 1, "bench --onnx: --threads must be >= 1, got ", o.threads);
  std::shared_ptr<nn::GraspModel> model;
  OnnxBenchResult r;
  if (o.checkpoint.empty()) {
    model = nn::make_model(nn::ModelConfig{});
    r.model = "GI-NNet RGB-D, cs 32 (PyTorch initialisation)";
  } else {
    model = nn::load_model(o.checkpoint);
    r.model = fs::path(o.checkpoint).filename().string() + " (" + model->config.arch + ", " +
              std::to_string(model->config.input_channels) + " channels)";
  }
  model->eval();
  r.threads = o.threads;
  r.repeats = o.repeats;
  r.size = o.size;
  omp_set_num_threads(o.threads);
  cv::setNumThreads(o.threads);
  const std::string script = pick(o.ort_script, "GRASP_ORT_SCRIPT", "ort_run.js");
  const std::string modules = pick(o.node_modules, "GRASP_NODE_MODULES", "npm/node_modules");

  interop::OnnxExportOptions eo;
  eo.dynamic_batch = true;
  eo.height = eo.width = o.size;
  const interop::OnnxExportSummary onnx = interop::export_onnx(*model, eo);
  const fs::path dir = fs::temp_directory_path() / ("grasp_bench_onnx." + std::to_string(::getpid()));
  fs::create_directories(dir);
  write_file_atomic(dir / "model.onnx", onnx.bytes.data(), onnx.bytes.size());

  std::mt19937_64 gen(1);
  for (int b : o.batches) {
    const ag::Tensor x = ag::Tensor::randn({b, model->config.input_channels, o.size, o.size}, gen);
    OnnxBenchRow row;
    row.batch = b;
    nn::GraspOutput ours;
    row.ours_ms = median_ms(o, "ours", b, [&] {
      ag::NoGradGuard ng;
      ours = model->forward(x);
    });
    const std::vector<int> dims(x.shape().begin(), x.shape().end());
    cv::Mat blob(static_cast<int>(dims.size()), dims.data(), CV_32F, const_cast<float*>(x.data()));
    // A network per batch size: one network fed batch 1 then batch 8 gave outputs 0.25 off ours
    // at batch 8 (OpenCV 4.6), a fresh one 1e-6.
    cv::dnn::Net net = cv::dnn::readNetFromONNX(onnx.bytes.data(), onnx.bytes.size());
    net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    std::vector<cv::Mat> outs;
    row.opencv_ms = median_ms(o, "opencv_dnn", b, [&] {
      net.setInput(blob, "x");
      net.forward(outs, std::vector<cv::String>{"pos", "cos", "sin", "width"});
    });
    const ag::Tensor* mine[4] = {&ours.pos, &ours.cos, &ours.sin, &ours.width};
    for (int i = 0; i < 4; ++i) {
      const float* p = outs[i].ptr<float>();
      const float* q = mine[i]->data();
      for (int64_t k = 0; k < mine[i]->numel(); ++k)
        row.max_abs_diff_opencv = std::max<double>(row.max_abs_diff_opencv, std::abs(p[k] - q[k]));
    }
    {
      std::ofstream f(dir / "x.f32", std::ios::binary);
      f.write(reinterpret_cast<const char*>(x.data()), static_cast<std::streamsize>(x.numel() * sizeof(float)));
    }
    std::string d;
    for (int v : dims) d += (d.empty() ? "" : ",") + std::to_string(v);
    row.ort_ms = ort_median_ms(o, script, modules, dir, d, r);
    r.rows.push_back(row);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  r.cpu = cpu_model();
  return r;
}

std::string format_onnx_bench_table(const OnnxBenchResult& r) {
  std::ostringstream s;
  char line[512];
  std::snprintf(line, sizeof line, "Model: %s, input %dx%d; CPU: %s, %d threads each; median of %d\n\n", r.model.c_str(),
                r.size, r.size, r.cpu.c_str(), r.threads, r.repeats);
  s << line;
  s << "| batch | grasp (ms) | OpenCV DNN (ms) | ONNX Runtime" << (r.ort_version.empty() ? "" : " " + r.ort_version)
    << " (ms) | OpenCV / grasp | ORT / grasp | max abs diff (OpenCV) |\n|---|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& row : r.rows) {
    char ort[32] = "n/a", ratio_ort[32] = "n/a";
    if (row.ort_ms >= 0) {
      std::snprintf(ort, sizeof ort, "%.1f", row.ort_ms);
      std::snprintf(ratio_ort, sizeof ratio_ort, "%.2fx", row.ort_ms / row.ours_ms);
    }
    std::snprintf(line, sizeof line, "| %d | %.1f | %.1f | %s | %.2fx | %s | %.1e |\n", row.batch, row.ours_ms,
                  row.opencv_ms, ort, row.opencv_ms / row.ours_ms, ratio_ort, row.max_abs_diff_opencv);
    s << line;
  }
  if (!r.ort_note.empty()) s << "\nONNX Runtime not run: " << r.ort_note << "\n";
  return s.str();
}

std::string format_onnx_bench_json(const OnnxBenchResult& r) {
  nlohmann::json j;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows) {
    const std::string suffix = row.batch == 1 ? "" : "_b" + std::to_string(row.batch);
    j["ginnet_infer_ms" + suffix] = row.ours_ms;
    j["opencv_dnn_infer_ms" + suffix] = row.opencv_ms;
    if (row.ort_ms >= 0) j["onnxruntime_infer_ms" + suffix] = row.ort_ms;
    rows.push_back({{"batch", row.batch}, {"grasp_ms", row.ours_ms}, {"opencv_dnn_ms", row.opencv_ms},
                    {"onnxruntime_ms", row.ort_ms < 0 ? nlohmann::json() : nlohmann::json(row.ort_ms)},
                    {"max_abs_diff_opencv", row.max_abs_diff_opencv}});
  }
  j["rows"] = rows;
  j["model"] = r.model;
  j["cpu"] = r.cpu;
  j["threads"] = r.threads;
  j["repeats"] = r.repeats;
  j["input_size"] = r.size;
  if (!r.ort_version.empty()) j["onnxruntime_version"] = r.ort_version;
  if (!r.ort_note.empty()) j["onnxruntime_note"] = r.ort_note;
  return j.dump(2);
}

}  // namespace grasp::bench
