// Speed benchmark of the training step, inference and a same-run Eigen SGEMM (the reference rate).
#include "bench/speed_bench.h"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <ctime>

#include "autograd/grad_mode.h"
#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/conv.h"
#include "autograd/storage.h"
#include "autograd/kernels/block_cache.h"
#include "common/check.h"
#include "nn/info.h"
#include "nn/loss.h"
#include "nn/models/factory.h"
#include "nn/models/vqvae.h"
#include "nn/optim.h"

namespace grasp::bench {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return "unknown";
}

double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

namespace {

using Clock = std::chrono::steady_clock;
using ag::Tensor;

// Linux keeps the peak resident set (VmHWM); writing 5 to clear_refs resets it to the current RSS.
bool reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  if (!out) return false;
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  return 0;
}

double median_of(std::vector<double> s) {
  std::sort(s.begin(), s.end());
  return s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
}

bool wanted(const SpeedBenchOptions& o, const std::string& name) {
  return o.only.empty() || std::find(o.only.begin(), o.only.end(), name) != o.only.end();
}

// Runs `once` warmup + repeats times; times the repeats and counts the conv FLOPs of the last one.
BenchCase time_case(const std::string& name, const SpeedBenchOptions& o, const std::function<void()>& once,
                    bool track_rss) {
  BenchCase c;
  c.name = name;
  std::fprintf(stderr, "bench: %s (%d warm-up + %d timed)", name.c_str(), o.warmup, o.repeats);
  kernels::release_block_cache();  // each case starts without the buffers cached by the one before
  ag::reset_storage_peak();
  const bool rss = track_rss && reset_peak_rss();
  for (int i = 0; i < o.warmup; ++i) once();
  for (int i = 0; i < o.repeats; ++i) {
    const double flops_before = kernels::conv_flops_dispatched();
    const double cpu0 = process_cpu_seconds();
    const auto t0 = Clock::now();
    once();
    c.seconds.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    c.cpu_seconds.push_back((process_cpu_seconds() - cpu0) / omp_get_max_threads());
    c.flops = kernels::conv_flops_dispatched() - flops_before;
    std::fprintf(stderr, " %.3fs", c.seconds.back());
  }
  std::fprintf(stderr, "\n");
  if (rss) c.peak_rss_mb = peak_rss_mb();
  c.peak_tensor_mb = static_cast<double>(ag::storage_stats().peak_live_bytes) / (1 << 20);
  c.median_s = median_of(c.seconds);
  c.min_s = *std::min_element(c.seconds.begin(), c.seconds.end());
  c.max_s = *std::max_element(c.seconds.begin(), c.seconds.end());
  c.median_cpu_s = median_of(c.cpu_seconds);
  return c;
}

BenchCase gemm_case(const SpeedBenchOptions& o) {
  const int n = o.gemm_size;
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  BenchCase r = time_case("gemm", o, [&] { c.noalias() = a * b; }, false);
  r.flops = 2.0 * n * n * static_cast<double>(n);
  return r;
}

// Random RGB-D-like input and a valid target ([pos 0..1, cos/sin -1..1, width 0..1]).
Tensor random_target(int n, int size, std::mt19937_64& gen) {
  Tensor pos = Tensor::uniform({n, 1, size, size}, gen, 0.f, 1.f);
  Tensor ang = Tensor::uniform({n, 2, size, size}, gen, -1.f, 1.f);
  Tensor wid = Tensor::uniform({n, 1, size, size}, gen, 0.f, 1.f);
  return ag::concat({pos, ang, wid}, 1);  // [N, 4, S, S]
}

BenchCase grasp_train_case(const std::string& name, const std::string& arch, const SpeedBenchOptions& o,
                           kernels::ConvPrecision precision = kernels::ConvPrecision::fp32) {
  const kernels::ScopedConvPrecision scoped(precision);
  BenchTraining b = make_bench_training(arch, o.batch, o.size);
  auto& model = b.model;
  auto& adam = *b.adam;
  const Tensor &x = b.input, &t = b.target;
  const uint64_t bgemm_before = kernels::bgemm_calls();
  BenchCase c = time_case(name, o, [&] {
    nn::GraspLoss loss = nn::grasp_loss(model->forward(x), t);
    adam.zero_grad();
    loss.total.backward();
    adam.step();
  }, true);
  c.bf16_gemm_calls = kernels::bgemm_calls() - bgemm_before;
  return c;
}

// GI-NNet inference of `batch` images per forward pass (eval mode, no graph).
BenchCase ginnet_infer_case(const std::string& name, int batch, const SpeedBenchOptions& o,
                            kernels::ConvPrecision precision = kernels::ConvPrecision::fp32) {
  const kernels::ScopedConvPrecision scoped(precision);
  nn::manual_seed(0);
  nn::ModelConfig mc;
  auto model = nn::make_model(mc);
  model->eval();
  std::mt19937_64 gen(2);
  const Tensor x = Tensor::randn({batch, mc.input_channels, o.size, o.size}, gen);  // [B, 4, S, S]
  const uint64_t bgemm_before = kernels::bgemm_calls();
  BenchCase c = time_case(name, o, [&] {
    ag::NoGradGuard no_grad;
    nn::GraspOutput out = model->forward(x);
  }, false);
  c.bf16_gemm_calls = kernels::bgemm_calls() - bgemm_before;
  return c;
}

BenchCase vqvae_train_case(const SpeedBenchOptions& o) {
  nn::manual_seed(0);
  nn::VQVAE vq;
  vq.train();
  nn::Adam adam(nn::trainable_parameters(vq), nn::AdamOptions{});
  std::mt19937_64 gen(3);
  const Tensor x = Tensor::randn({o.batch, vq.config.in_channels, o.size, o.size}, gen);  // [N, 3, S, S]
  return time_case("vqvae_train", o, [&] {
    Tensor loss = vq.loss(vq.forward(x), x);
    adam.zero_grad();
    loss.backward();
    adam.step();
  }, true);
}

}  // namespace

const BenchCase* SpeedBenchResult::find(const std::string& name) const {
  for (const auto& c : cases)
    if (c.name == name) return &c;
  return nullptr;
}

BenchTraining make_bench_training(const std::string& arch, int batch, int size) {
  nn::manual_seed(0);
  nn::ModelConfig mc;
  mc.arch = arch;
  if (arch == "rginnet") mc.input_channels = 3;  // RGB through the (frozen) VQ-VAE front end
  BenchTraining b;
  b.model = nn::make_model(mc);
  b.model->train();
  b.adam = std::make_unique<nn::Adam>(nn::trainable_parameters(*b.model), nn::AdamOptions{});
  std::mt19937_64 gen(1);
  b.input = Tensor::randn({batch, mc.input_channels, size, size}, gen);  // [N, C, S, S]
  b.target = random_target(batch, size, gen);                            // [N, 4, S, S]
  return b;
}

SpeedBenchResult run_speed_bench(const SpeedBenchOptions& o) {
  GRASP_CHECK(o.batch >= 1, "bench: --batch must be >= 1, got ", o.batch);
  GRASP_CHECK(o.size >= 16 && o.size % 4 == 0, "bench: --size must be a multiple of 4 and >= 16, got ", o.size);
  GRASP_CHECK(o.warmup >= 0, "bench: --warmup must be >= 0, got ", o.warmup);
  GRASP_CHECK(o.repeats >= 1, "bench: --repeats must be >= 1, got ", o.repeats);
  GRASP_CHECK(o.gemm_size >= 16, "bench: --gemm-size must be >= 16, got ", o.gemm_size);
  const std::vector<std::string> known = {"gemm",          "ginnet_train",      "ginnet_infer",
                                          "ginnet_infer_batch", "grconvnet_train", "vqvae_train",
                                          "rginnet_train", "ginnet_train_bf16", "ginnet_infer_bf16",
                                          "rginnet_train_bf16"};
  for (const auto& n : o.only)
    GRASP_CHECK(std::find(known.begin(), known.end(), n) != known.end(), "bench: unknown case '", n,
                "' (known: gemm, ginnet_train, ginnet_infer, ginnet_infer_batch, grconvnet_train, vqvae_train, "
                "rginnet_train, ginnet_train_bf16, ginnet_infer_bf16, rginnet_train_bf16)");
  // The bf16 cases: run when named (set_conv_precision then fails with its one line on a CPU
  // without AVX512_BF16), and by default where the CPU has the instructions.
  const bool bf16 = !o.only.empty() || kernels::cpu_has_bf16();
  if (o.only.empty() && !bf16)
    std::fprintf(stderr, "bench: this CPU has no AVX512_BF16: the bf16 cases (ginnet_train_bf16, ginnet_infer_bf16, rginnet_train_bf16) are left out\n");
  SpeedBenchResult r;
  r.options = o;
  r.threads = omp_get_max_threads();
  r.cpu = cpu_model();
  if (wanted(o, "gemm")) r.cases.push_back(gemm_case(o));
  if (wanted(o, "ginnet_train")) r.cases.push_back(grasp_train_case("ginnet_train", "ginnet", o));
  if (wanted(o, "ginnet_infer")) r.cases.push_back(ginnet_infer_case("ginnet_infer", 1, o));
  // After the fp32 GI-NNet cases, in the same run.
  const auto bf16_precision = kernels::ConvPrecision::bf16;
  if (bf16 && wanted(o, "ginnet_train_bf16"))
    r.cases.push_back(grasp_train_case("ginnet_train_bf16", "ginnet", o, bf16_precision));
  if (bf16 && wanted(o, "ginnet_infer_bf16"))
    r.cases.push_back(ginnet_infer_case("ginnet_infer_bf16", 1, o, bf16_precision));
  if (wanted(o, "ginnet_infer_batch")) r.cases.push_back(ginnet_infer_case("ginnet_infer_batch", o.batch, o));
  if (wanted(o, "grconvnet_train")) r.cases.push_back(grasp_train_case("grconvnet_train", "grconvnet", o));
  if (wanted(o, "vqvae_train")) r.cases.push_back(vqvae_train_case(o));
  if (wanted(o, "rginnet_train")) r.cases.push_back(grasp_train_case("rginnet_train", "rginnet", o));
  if (bf16 && wanted(o, "rginnet_train_bf16"))
    r.cases.push_back(grasp_train_case("rginnet_train_bf16", "rginnet", o, bf16_precision));
  return r;
}

std::string format_bench_table(const SpeedBenchResult& r) {
  std::ostringstream s;
  const BenchCase* gemm = r.find("gemm");
  char line[512];
  std::snprintf(line, sizeof line, "CPU: %s, %d threads; training batch %d, inference batch 1, input %dx%d; median of %d\n\n",
                r.cpu.c_str(), r.threads, r.options.batch, r.options.size, r.options.size, r.options.repeats);
  s << line;
  s << "| case | median | min - max | CPU / threads | GFLOP/s | / GEMM | peak RSS (MiB) | peak tensors (MiB) |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : r.cases) {
    const bool ms = c.median_s < 1.0;
    const double f = ms ? 1e3 : 1.0;
    const char* unit = ms ? "ms" : "s";
    std::string ratio = gemm && gemm->gflops() > 0 ? std::to_string(c.gflops() / gemm->gflops()) : "-";
    if (ratio != "-") ratio = ratio.substr(0, ratio.find('.') + 3);
    std::string rss = c.peak_rss_mb > 0 ? std::to_string(static_cast<long>(c.peak_rss_mb + 0.5)) : "-";
    std::snprintf(line, sizeof line, "| %s | %.3g %s | %.3g - %.3g %s | %.3g %s | %.1f | %s | %s | %.0f |\n",
                  c.name.c_str(), c.median_s * f, unit, c.min_s * f, c.max_s * f, unit, c.median_cpu_s * f, unit,
                  c.gflops(), ratio.c_str(), rss.c_str(), c.peak_tensor_mb);
    s << line;
  }
  return s.str();
}

std::string format_bench_json(const SpeedBenchResult& r) {
  nlohmann::json j;
  auto put = [&](const char* key, const std::string& name, const std::function<double(const BenchCase&)>& f) {
    if (const BenchCase* c = r.find(name)) j[key] = f(*c);
  };
  put("gemm_gflops", "gemm", [](const BenchCase& c) { return c.gflops(); });
  put("ginnet_train_step_s", "ginnet_train", [](const BenchCase& c) { return c.median_s; });
  put("ginnet_train_gflops", "ginnet_train", [](const BenchCase& c) { return c.gflops(); });
  put("ginnet_train_peak_rss_mb", "ginnet_train", [](const BenchCase& c) { return c.peak_rss_mb; });
  put("ginnet_infer_ms", "ginnet_infer", [](const BenchCase& c) { return c.median_s * 1e3; });
  put("ginnet_infer_gflops", "ginnet_infer", [](const BenchCase& c) { return c.gflops(); });
  put("ginnet_infer_images_per_s", "ginnet_infer", [](const BenchCase& c) { return 1.0 / c.median_s; });
  // Batch inference (grasp eval --batch): images per second at the training batch size.
  const std::string batch_key = "ginnet_infer_b" + std::to_string(r.options.batch) + "_images_per_s";
  put(batch_key.c_str(), "ginnet_infer_batch", [&](const BenchCase& c) { return r.options.batch / c.median_s; });
  put("ginnet_train_step_bf16_s", "ginnet_train_bf16", [](const BenchCase& c) { return c.median_s; });
  put("ginnet_train_bf16_peak_rss_mb", "ginnet_train_bf16", [](const BenchCase& c) { return c.peak_rss_mb; });
  put("ginnet_infer_bf16_ms", "ginnet_infer_bf16", [](const BenchCase& c) { return c.median_s * 1e3; });
  put("grconvnet_train_step_s", "grconvnet_train", [](const BenchCase& c) { return c.median_s; });
  put("vqvae_train_step_s", "vqvae_train", [](const BenchCase& c) { return c.median_s; });
  put("rginnet_train_step_s", "rginnet_train", [](const BenchCase& c) { return c.median_s; });
  put("rginnet_train_step_bf16_s", "rginnet_train_bf16", [](const BenchCase& c) { return c.median_s; });
  j["threads"] = r.threads;
  j["cpu"] = r.cpu;
  j["batch"] = r.options.batch;
  j["input_size"] = r.options.size;
  j["repeats"] = r.options.repeats;
  j["gemm_size"] = r.options.gemm_size;
  nlohmann::json cases = nlohmann::json::array();
  for (const auto& c : r.cases)
    cases.push_back({{"name", c.name}, {"median_s", c.median_s}, {"min_s", c.min_s}, {"max_s", c.max_s},
                     {"seconds", c.seconds}, {"median_cpu_s", c.median_cpu_s}, {"cpu_seconds", c.cpu_seconds},
                     {"flops", c.flops}, {"gflops", c.gflops()}, {"peak_rss_mb", c.peak_rss_mb},
                     {"peak_tensor_mb", c.peak_tensor_mb}, {"bf16_gemm_calls", c.bf16_gemm_calls}});
  j["cases"] = cases;
  return j.dump(2);
}

}  // namespace grasp::bench
