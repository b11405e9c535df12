// `grasp bench`: training-step, inference and GEMM speed of the models on this machine, in one run.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "nn/models/grasp_model.h"
#include "nn/optim.h"

namespace grasp::bench {

struct SpeedBenchOptions {
  int batch = 8;         // training-step batch (inference always runs at batch 1)
  int size = 224;        // input side S: inputs are [N, C, S, S]
  int warmup = 1;        // untimed runs before each case
  int repeats = 5;       // timed runs per case; the median is reported
  int gemm_size = 2048;  // Eigen SGEMM n x n x n, measured in the same run as the reference rate
  // Cases to run (empty: all): gemm, ginnet_train, ginnet_infer (batch 1), ginnet_infer_batch
  // (`batch` images a pass), grconvnet_train, vqvae_train, rginnet_train (frozen VQ-VAE encoder +
  // decoder + GI-NNet RGB), ginnet_train_bf16, ginnet_infer_bf16 and rginnet_train_bf16 (those
  // cases under ConvPrecision::bf16; left out, with a note, on a CPU without AVX512_BF16 unless named).
  std::vector<std::string> only;
  // Conv arithmetic of `grasp bench --layers` (fp32 | bf16); the cases above fix their own.
  std::string precision = "fp32";
};

// One timed case: the median and spread of `repeats` runs, and the direct-convolution FLOPs of one run.
struct BenchCase {
  std::string name;
  std::vector<double> seconds;  // every timed run
  double median_s = 0, min_s = 0, max_s = 0;
  // Process CPU seconds of every timed run divided by the thread count: the wall time the run
  // would take with its cores to itself (steadier than wall time on a shared machine).
  std::vector<double> cpu_seconds;
  double median_cpu_s = 0;
  double flops = 0;             // conv FLOPs (direct-convolution count) of one run; GEMM: 2 n^3
  double gflops() const { return median_s > 0 ? flops / median_s * 1e-9 : 0; }
  double peak_rss_mb = 0;       // process peak resident set during this case (0 if not measured)
  double peak_tensor_mb = 0;    // most tensor storage live at once during this case
  uint64_t bf16_gemm_calls = 0;  // bgemm calls during this case (0 unless it ran in bf16)
};

struct SpeedBenchResult {
  std::vector<BenchCase> cases;
  int threads = 0;
  std::string cpu;
  SpeedBenchOptions options;
  const BenchCase* find(const std::string& name) const;  // nullptr when not run
};

// A grasp model (ginnet, rginnet: RGB through the frozen VQ-VAE, grconvnet) seeded and in training
// mode, its Adam, and a random batch: input [N, C, S, S], a valid target [N, 4, S, S].
struct BenchTraining {
  std::shared_ptr<nn::GraspModel> model;
  std::unique_ptr<nn::Adam> adam;
  ag::Tensor input, target;
};
BenchTraining make_bench_training(const std::string& arch, int batch, int size);

// CPU seconds of this process, all threads (CLOCK_PROCESS_CPUTIME_ID).
double process_cpu_seconds();

// The "model name" of /proc/cpuinfo ("unknown" when absent).
std::string cpu_model();

// Runs the cases; progress lines go to stderr. Throws grasp::Error for bad options.
SpeedBenchResult run_speed_bench(const SpeedBenchOptions& options);

// Markdown table: case, median s, min-max, GFLOP/s, ratio to the same-run GEMM, peak RSS and tensors.
std::string format_bench_table(const SpeedBenchResult& r);
// The flat keys of the issues (gemm_gflops, ginnet_train_step_s, ginnet_train_gflops, ginnet_infer_ms,
// ginnet_infer_images_per_s, ginnet_infer_bB_images_per_s (B = the batch),
// ginnet_train_peak_rss_mb, grconvnet_train_step_s, vqvae_train_step_s, ginnet_train_step_bf16_s,
// ginnet_infer_bf16_ms, rginnet_train_step_s, rginnet_train_step_bf16_s, threads, cpu) plus every case in full under "cases".
std::string format_bench_json(const SpeedBenchResult& r);

}  // namespace grasp::bench
