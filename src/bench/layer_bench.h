// `grasp bench --layers`: where a GI-NNet training step's time goes, per convolution layer and pass
// (algorithm, executed FLOPs, time, rate against the same-run SGEMM), and the rest by op.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "autograd/profile.h"
#include "bench/speed_bench.h"

namespace grasp::bench {

struct LayerPass {
  std::string layer;  // the weight's parameter name, e.g. "inception2.conv_cat3pre"
  std::string pass;   // forward | input grad | weight grad
  std::string algo;   // gemm | fft | direct
  std::string geometry;  // e.g. "8x32x112x112 -> 64, 3x3 s1 p1"
  double seconds = 0;    // per step (mean of the timed steps)
  double flops = 0;      // executed by the algorithm, per step
  double gflops() const { return seconds > 0 ? flops / seconds * 1e-9 : 0; }
};

struct LayerBenchResult {
  std::vector<LayerPass> convs;        // in the order the step runs them
  std::vector<ag::OpTime> other_ops;   // per step; convolutions left out
  double step_s = 0;                   // forward + loss + backward + Adam, per step (mean)
  double step_cpu_s = 0;               // process CPU seconds per step / threads (steadier on a shared machine)
  double conv_s = 0, adam_s = 0;       // per step
  double sgemm_gflops = 0;             // Eigen SGEMM n^3 in the same run, all threads
  int threads = 0, steps = 0;
  std::string arch;
  SpeedBenchOptions options;
};

// Training steps of `arch` (ginnet: RGB-D, 592,300 parameters; rginnet: RGB through the frozen
// VQ-VAE; grconvnet) at options.batch x options.size, profiled.
LayerBenchResult run_layer_bench(const SpeedBenchOptions& options, const std::string& arch = "ginnet");
std::string format_layer_table(const LayerBenchResult& r);  // Markdown
// Stacked bars per convolution layer (forward, input gradient, weight gradient) plus the rest.
void draw_layer_chart(const LayerBenchResult& r, const std::filesystem::path& png);

}  // namespace grasp::bench
