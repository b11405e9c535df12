// The per-layer profile of a training step (kernels' call record and the engine's op times).
#include "bench/layer_bench.h"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <array>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "autograd/kernels/conv.h"
#include "common/check.h"
#include "nn/info.h"
#include "nn/loss.h"
#include "nn/models/factory.h"
#include "nn/optim.h"
#include "bench/speed_bench.h"

namespace grasp::bench {

namespace {

using Clock = std::chrono::steady_clock;
using ag::Tensor;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

const char* algo_name(const kernels::ConvCall& c) {
  switch (c.algo) {
    case kernels::ConvAlgo::Fft:
      if (c.shared_input) return c.bf16 ? "fft bf16, shared tiles" : "fft, shared tiles";
      return c.bf16 ? "fft bf16" : "fft";
    case kernels::ConvAlgo::Direct: return "direct";
    default: return c.bf16 ? "gemm bf16" : "gemm";
  }
}

// The layer's own pass: a transposed convolution runs its forward as the kernel's input gradient.
const char* pass_name(const kernels::ConvCall& c) {
  using P = kernels::ConvPass;
  const P p = !c.transposed ? c.pass : c.pass == P::input_grad ? P::forward : c.pass == P::forward ? P::input_grad : c.pass;
  return p == P::forward ? "forward" : p == P::input_grad ? "input grad" : "weight grad";
}

std::string geometry_text(const kernels::ConvGeom& g) {
  return str_cat(g.N, "x", g.C_in, "x", g.H, "x", g.W, " -> ", g.C_out, ", ", g.kH, "x", g.kW, " s", g.stride_h, " p",
                 g.pad_h);
}

double sgemm_gflops(int n) {
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  c.noalias() = a * b;  // warm-up
  std::vector<double> s;
  for (int i = 0; i < 3; ++i) {
    const auto t0 = Clock::now();
    c.noalias() = a * b;
    s.push_back(seconds_since(t0));
  }
  std::sort(s.begin(), s.end());
  return 2.0 * n * n * static_cast<double>(n) / s[1] * 1e-9;
}

}  // namespace

LayerBenchResult run_layer_bench(const SpeedBenchOptions& o, const std::string& arch) {
  GRASP_CHECK(arch == "ginnet" || arch == "rginnet" || arch == "grconvnet",
              "bench --layers: --arch expects ginnet, rginnet or grconvnet, got '", arch, "'");
  GRASP_CHECK(o.batch >= 1 && o.size >= 8 && o.size % 4 == 0 && o.repeats >= 1,
              "bench --layers: expected batch >= 1, size a multiple of 4 (>= 8) and repeats >= 1, got batch ", o.batch,
              ", size ", o.size, ", repeats ", o.repeats);
  LayerBenchResult r;
  r.options = o;
  r.arch = arch;
  r.threads = omp_get_max_threads();
  r.steps = o.repeats;
  r.sgemm_gflops = sgemm_gflops(o.gemm_size);
  const kernels::ScopedConvPrecision precision(kernels::conv_precision_from_name(o.precision, "bench --precision"));
  BenchTraining b = make_bench_training(arch, o.batch, o.size);
  auto& model = b.model;
  nn::Adam& adam = *b.adam;
  const Tensor &x = b.input, &t = b.target;
  auto step = [&](bool profiled) {
    if (profiled) ag::op_profile_mark();
    nn::GraspLoss loss = nn::grasp_loss(model->forward(x), t);
    adam.zero_grad();
    loss.total.backward();
    const auto t0 = Clock::now();
    adam.step();
    return seconds_since(t0);
  };
  std::fprintf(stderr, "bench --layers: %s training step, batch %d at %d px, precision %s, %d warm-up + %d profiled steps\n",
               arch.c_str(), o.batch, o.size, o.precision.c_str(), o.warmup, o.repeats);
  for (int i = 0; i < o.warmup; ++i) step(false);
  kernels::start_conv_profile();
  ag::start_op_profile();
  const auto t0 = Clock::now();
  const double cpu0 = process_cpu_seconds();
  for (int i = 0; i < o.repeats; ++i) r.adam_s += step(true);
  r.step_s = seconds_since(t0) / o.repeats;
  r.step_cpu_s = (process_cpu_seconds() - cpu0) / o.repeats / r.threads;
  std::vector<ag::OpTime> ops = ag::stop_op_profile();
  const std::vector<kernels::ConvCall> calls = kernels::stop_conv_profile();
  r.adam_s /= o.repeats;

  // Convolution calls by (layer, pass), in first-seen order; named by their weight's parameter.
  // A call with more output channels than its tag's weight ran several layers concatenated (the heads).
  std::map<const void*, std::pair<std::string, int64_t>> names;  // weight -> (layer, output channels)
  for (const auto& [name, p] : model->named_parameters())
    if (name.size() > 7 && name.compare(name.size() - 7, 7, ".weight") == 0 && p.dim() > 0)
      names[p.data()] = {name.substr(0, name.size() - 7), p.size(0)};
  std::map<std::pair<std::string, std::string>, size_t> row_of;
  for (const auto& c : calls) {
    std::string layer = "(unnamed)";
    if (const auto it = names.find(c.tag); it != names.end()) {
      layer = it->second.first;
      if (!c.transposed && c.geom.C_out > it->second.second)
        layer += "+" + std::to_string(c.geom.C_out / it->second.second - 1);
    }
    const auto key = std::make_pair(layer, std::string(pass_name(c)));
    if (!row_of.count(key)) {
      row_of[key] = r.convs.size();
      r.convs.push_back({layer, key.second, algo_name(c), geometry_text(c.geom), 0, 0});
    }
    LayerPass& row = r.convs[row_of[key]];
    row.seconds += c.seconds / o.repeats;
    row.flops += c.flops / o.repeats;
    r.conv_s += c.seconds / o.repeats;
  }
  // Grouped by layer (the order of their forward passes), then forward, input and weight gradient.
  std::map<std::string, size_t> first;
  for (const auto& p : r.convs) first.emplace(p.layer, first.size());
  auto pass_rank = [](const std::string& p) { return p == "forward" ? 0 : p == "input grad" ? 1 : 2; };
  std::stable_sort(r.convs.begin(), r.convs.end(), [&](const LayerPass& a, const LayerPass& b) {
    return std::make_pair(first[a.layer], pass_rank(a.pass)) < std::make_pair(first[b.layer], pass_rank(b.pass));
  });
  for (auto& op : ops) {
    if (op.op == "conv2d" || op.op == "dropout_conv2d" || op.op == "conv_transpose2d") continue;
    op.forward_s /= o.repeats;
    op.backward_s /= o.repeats;
    op.calls /= o.repeats;
    r.other_ops.push_back(op);
  }
  return r;
}

std::string format_layer_table(const LayerBenchResult& r) {
  std::string s = str_cat(r.arch, " training step, batch ", r.options.batch, " at ", r.options.size, " px, ", r.threads,
                          " threads, precision ", r.options.precision, ", mean of ", r.steps, " steps: ", r.step_s, " s (convolutions ", r.conv_s, " s, Adam ",
                          r.adam_s, " s), CPU / threads ", r.step_cpu_s, " s per step; same-run SGEMM ", r.sgemm_gflops, " GFLOP/s (Eigen ", r.options.gemm_size, "^3)\n\n");
  s += "| layer | pass | algorithm | geometry (N x C x H x W -> C_out) | GFLOP executed | ms | GFLOP/s | of SGEMM |\n";
  s += "|---|---|---|---|---:|---:|---:|---:|\n";
  char line[512];
  for (const auto& p : r.convs) {
    std::snprintf(line, sizeof line, "| %s | %s | %s | %s | %.2f | %.1f | %.1f | %.0f %% |\n", p.layer.c_str(),
                  p.pass.c_str(), p.algo.c_str(), p.geometry.c_str(), p.flops * 1e-9, p.seconds * 1e3, p.gflops(),
                  100.0 * p.gflops() / std::max(r.sgemm_gflops, 1e-9));
    s += line;
  }
  for (const auto& p : r.convs)
    if (p.layer.find('+') != std::string::npos) {
      s += "\n" + p.layer + ": one convolution for " + p.layer.substr(0, p.layer.find('+')) + " and " +
           p.layer.substr(p.layer.find('+') + 1) + " more layers of its shape, their weights concatenated (the heads).\n";
      break;
    }
  for (const auto& p : r.convs)
    if (p.algo.find("shared tiles") != std::string::npos) {
      s += "\nshared tiles: " + p.layer +
           "'s weight gradient ran in one pass with its input gradient (a transposed convolution's backward): the "
           "output gradient's tiles, which both read, were transformed once, in the input-gradient row's time.\n";
      break;
    }
  s += "\n| not a convolution | forward ms | backward ms | calls |\n|---|---:|---:|---:|\n";
  double rest = 0;
  for (const auto& op : r.other_ops) {
    std::snprintf(line, sizeof line, "| %s | %.1f | %.1f | %ld |\n", op.op.c_str(), op.forward_s * 1e3,
                  op.backward_s * 1e3, op.calls);
    s += line;
    rest += op.forward_s + op.backward_s;
  }
  std::snprintf(line, sizeof line, "| Adam | %.1f | | 1 |\n", r.adam_s * 1e3);
  s += line;
  const double unaccounted = r.step_s - r.conv_s - rest - r.adam_s;
  std::snprintf(line, sizeof line, "| the rest (engine, gradient sums at fan-in, freeing) | %.1f | | |\n", unaccounted * 1e3);
  s += line;
  return s;
}

void draw_layer_chart(const LayerBenchResult& r, const std::filesystem::path& png) {
  // One bar per layer: forward, input gradient, weight gradient stacked; then the non-conv ops and Adam.
  std::vector<std::string> layers;
  std::map<std::string, std::array<double, 3>> ms;
  for (const auto& p : r.convs) {
    if (!ms.count(p.layer)) layers.push_back(p.layer), ms[p.layer] = {0, 0, 0};
    ms[p.layer][p.pass == "forward" ? 0 : p.pass == "input grad" ? 1 : 2] += p.seconds * 1e3;
  }
  double other = r.adam_s * 1e3;
  for (const auto& op : r.other_ops) other += (op.forward_s + op.backward_s) * 1e3;
  layers.push_back("not conv");
  ms["not conv"] = {other, 0, 0};
  double top = 1;
  for (const auto& [k, v] : ms) top = std::max(top, v[0] + v[1] + v[2]);
  const int bar = 26, gap = 10, left = 70, h = 420, bottom = 170;
  cv::Mat img(h + bottom, left + static_cast<int>(layers.size()) * (bar + gap) + 280, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar colors[3] = {{200, 120, 40}, {60, 160, 60}, {40, 90, 210}};
  const char* legend[3] = {"forward", "input grad", "weight grad"};
  for (int k = 0; k <= 4; ++k) {
    const int y = h - static_cast<int>(h * 0.9 * k / 4);
    cv::line(img, {left, y}, {img.cols - 280, y}, cv::Scalar(230, 230, 230), 1);
    cv::putText(img, str_cat(static_cast<int>(top * k / 4)), {8, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {80, 80, 80}, 1, cv::LINE_AA);
  }
  cv::putText(img, "ms per step", {8, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {30, 30, 30}, 1, cv::LINE_AA);
  for (size_t i = 0; i < layers.size(); ++i) {
    const int x = left + static_cast<int>(i) * (bar + gap);
    double acc = 0;
    for (int k = 0; k < 3; ++k) {
      const double v = ms[layers[i]][k];
      const int y0 = h - static_cast<int>(h * 0.9 * acc / top), y1 = h - static_cast<int>(h * 0.9 * (acc + v) / top);
      cv::rectangle(img, {x, y1}, {x + bar, y0}, layers[i] == "not conv" ? cv::Scalar(150, 150, 150) : colors[k], cv::FILLED);
      acc += v;
    }
    // Layer names written downwards under the bars.
    cv::Mat label(bar, bottom - 10, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, layers[i], {2, bar - 9}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {30, 30, 30}, 1, cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_CLOCKWISE);
    rotated.copyTo(img(cv::Rect(x, h + 6, rotated.cols, rotated.rows)));
  }
  for (int k = 0; k < 3; ++k) {
    const int y = 30 + 22 * k;
    cv::rectangle(img, {img.cols - 260, y - 10}, {img.cols - 246, y + 2}, colors[k], cv::FILLED);
    cv::putText(img, legend[k], {img.cols - 240, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {30, 30, 30}, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {img.cols - 260, 86}, {img.cols - 246, 98}, cv::Scalar(150, 150, 150), cv::FILLED);
  cv::putText(img, "BN, ReLU, pool, loss, Adam", {img.cols - 240, 96}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {30, 30, 30}, 1, cv::LINE_AA);
  GRASP_RUNTIME_CHECK(cv::imwrite(png.string(), img), "bench --layers: cannot write ", png.string());
}

}  // namespace grasp::bench
