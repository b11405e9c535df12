// Conv kernel benchmarks at GI-NNet layer shapes (GFLOP/s of direct-conv FLOPs) next to an Eigen SGEMM.
#include <benchmark/benchmark.h>

#include <omp.h>

#include <Eigen/Core>
#include <ctime>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/conv.h"
#include "autograd/kernels/sgemm.h"

namespace {

using grasp::kernels::ConvAlgo;
using grasp::kernels::ConvGeom;
namespace kn = grasp::kernels;

// One conv layer of GI-NNet. A transposed conv is stored as its conv geometry (see conv.h):
// its forward pass is conv2d_backward_input, its input grad conv2d_forward, its weight grad
// conv2d_backward_weight with the roles of x and gy swapped.
struct Layer {
  std::string name;
  ConvGeom g;  // N is set per case
  bool transposed = false;
  bool needs_input_grad = true;  // false for conv1 (its input is the image)
};

ConvGeom geom(int C_in, int H, int C_out, int k, int stride, int pad) {
  ConvGeom g;
  g.C_in = C_in, g.H = g.W = H, g.C_out = C_out, g.kH = g.kW = k;
  g.stride_h = g.stride_w = stride, g.pad_h = g.pad_w = pad;
  return g;
}

// Transposed conv Ci -> Co on an h x h input (kernel k, stride s, pad p, output pad op).
ConvGeom transposed(int Ci, int Co, int h, int k, int s, int p, int op) {
  return geom(Co, (h - 1) * s - 2 * p + k + op, Ci, k, s, p);
}

std::vector<Layer> ginnet_layers() {
  return {
      {"conv1_4to32_k9_224", geom(4, 224, 32, 9, 1, 4), false, false},
      {"conv2_32to64_k4s2_224", geom(32, 224, 64, 4, 2, 1)},
      {"conv3_64to128_k4s2_112", geom(64, 112, 128, 4, 2, 1)},
      {"incep_1x1_128to36_56", geom(128, 56, 36, 1, 1, 0)},
      {"incep_1x1_128to32_56", geom(128, 56, 32, 1, 1, 0)},
      {"incep_1x1_128to8_56", geom(128, 56, 8, 1, 1, 0)},
      {"incep_3x3_32to68_56", geom(32, 56, 68, 3, 1, 1)},
      {"incep_5x5_8to16_56", geom(8, 56, 16, 5, 1, 2)},
      {"convT4_128to64_k4s2_56to113", transposed(128, 64, 56, 4, 2, 1, 1), true},
      {"convT5_64to32_k4s2_113to225", transposed(64, 32, 113, 4, 2, 2, 1), true},
      {"convT6_32to32_k9_225", transposed(32, 32, 225, 9, 1, 4, 0), true},
      {"head_2x2_32to1_225", geom(32, 225, 1, 2, 1, 0)},
  };
}

// How many times each layer runs in one GI-NNet forward pass (5 inception blocks, 4 heads;
// the pool branch's 1x1 128->8 is the third 1x1 again).
int ginnet_repeats(const std::string& name) {
  if (name == "incep_1x1_128to8_56") return 10;
  if (name.rfind("incep_", 0) == 0) return 5;
  if (name.rfind("head_", 0) == 0) return 4;
  return 1;
}

std::vector<float> random_buffer(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (auto& e : v) e = u(rng);
  return v;
}

// Buffers of one layer at one batch size: conv-geometry input x, output y, weight, bias and grads.
struct LayerBuffers {
  ConvGeom g;
  std::vector<float> x, y, w, b, gx, gy, gw, gb;
  explicit LayerBuffers(ConvGeom geom_) : g(geom_) {
    const size_t nx = size_t(g.N) * g.C_in * g.H * g.W, ny = size_t(g.N) * g.C_out * g.H_out() * g.W_out();
    const size_t nw = size_t(g.C_out) * g.C_in * g.kH * g.kW;
    x = random_buffer(nx, 1), gx = random_buffer(nx, 2), y = random_buffer(ny, 3), gy = random_buffer(ny, 4);
    w = random_buffer(nw, 5), gw = random_buffer(nw, 6), b = random_buffer(g.C_out, 7), gb = random_buffer(g.C_out, 8);
  }
  // Layer forward; returns its direct-conv FLOPs.
  double forward(const Layer& l) {
    if (l.transposed) kn::conv2d_backward_input(g, y.data(), w.data(), x.data());
    else kn::conv2d_forward(g, x.data(), w.data(), b.data(), y.data());
    return g.flops();
  }
  // Layer backward (weight grad, and input grad when the layer needs it); returns its FLOPs.
  double backward(const Layer& l) {
    if (l.transposed) {
      // grad of the ConvT input and of its weight, in one call as the model's backward does
      kn::conv2d_forward_and_backward_weight(g, gx.data(), w.data(), gy.data(), y.data(), gw.data(), nullptr);
      return 2 * g.flops();
    }
    kn::conv2d_backward_weight(g, x.data(), gy.data(), gw.data(), gb.data());
    if (!l.needs_input_grad) return g.flops();
    kn::conv2d_backward_input(g, gy.data(), w.data(), gx.data());
    return 2 * g.flops();
  }
};

double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Process CPU time across all threads, to rate a run on a shared (oversubscribed) machine.
struct CpuClock {
  double start = process_cpu_seconds();
  double elapsed() const { return process_cpu_seconds() - start; }
};

// GFLOPS: direct-conv FLOPs per wall second. GFLOPS_cpu: per (process CPU seconds / threads), i.e.
// the wall rate the run would have had with its threads alone on their cores.
void set_gflops(benchmark::State& state, double flops_per_iter, const CpuClock& cpu) {
  state.counters["GFLOPS"] = benchmark::Counter(flops_per_iter * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  const double cpu_wall = cpu.elapsed() / omp_get_max_threads();
  if (cpu_wall > 0.0) state.counters["GFLOPS_cpu"] = flops_per_iter * 1e-9 * double(state.iterations()) / cpu_wall;
}

void bm_layer(benchmark::State& state, Layer l, int batch, bool train, ConvAlgo algo, kn::ConvPrecision precision) {
  if (precision == kn::ConvPrecision::bf16 && !kn::cpu_has_bf16()) return state.SkipWithError("no AVX512_BF16");
  const kn::ScopedConvPrecision scoped(precision);
  kn::set_conv_algo(algo);
  l.g.N = batch;
  LayerBuffers buf(l.g);
  buf.forward(l);  // warm-up: first-touch pages and cached buffers
  if (train) buf.backward(l);
  double flops = 0.0;
  const CpuClock cpu;
  for (auto _ : state) {
    flops = buf.forward(l);
    if (train) flops += buf.backward(l);
    benchmark::ClobberMemory();
  }
  set_gflops(state, flops, cpu);
  const ConvAlgo used = kn::choose_conv_algo(l.g);
  state.SetLabel(used == ConvAlgo::Fft ? "fft" : used == ConvAlgo::Direct ? "direct" : "gemm");
  kn::set_conv_algo(ConvAlgo::Auto);
}

// All conv layers of one GI-NNet pass (with their repeat counts): training (forward + backward)
// at batch 8 or inference (forward) at batch 1.
void bm_ginnet_convs(benchmark::State& state, int batch, bool train, kn::ConvPrecision precision) {
  if (precision == kn::ConvPrecision::bf16 && !kn::cpu_has_bf16()) return state.SkipWithError("no AVX512_BF16");
  const kn::ScopedConvPrecision scoped(precision);
  std::vector<Layer> layers = ginnet_layers();
  std::vector<LayerBuffers> bufs;
  for (auto& l : layers) {
    l.g.N = batch;
    bufs.emplace_back(l.g);
  }
  for (size_t i = 0; i < layers.size(); ++i) {  // warm-up
    bufs[i].forward(layers[i]);
    if (train) bufs[i].backward(layers[i]);
  }
  double flops = 0.0;
  const CpuClock cpu;
  for (auto _ : state) {
    flops = 0.0;
    for (size_t i = 0; i < layers.size(); ++i)
      for (int r = 0; r < ginnet_repeats(layers[i].name); ++r) flops += bufs[i].forward(layers[i]);
    if (train)
      for (size_t i = layers.size(); i-- > 0;)
        for (int r = 0; r < ginnet_repeats(layers[i].name); ++r) flops += bufs[i].backward(layers[i]);
    benchmark::ClobberMemory();
  }
  set_gflops(state, flops, cpu);
}

void bm_eigen_gemm(benchmark::State& state) {
  const int n = int(state.range(0));
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  const CpuClock cpu;
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  set_gflops(state, 2.0 * n * n * n, cpu);
}

// One thread's sgemm or bgemm at a conv GEMM shape (conv2's forward tile: M = C_out, N = columns,
// P = C_in k^2), single-threaded as the conv kernels call them.
void bm_tile_gemm(benchmark::State& state, int M, int N, int P, bool bf16) {
  if (bf16 && !kn::cpu_has_bf16()) return state.SkipWithError("no AVX512_BF16");
  const std::vector<float> a = random_buffer(size_t(M) * P, 1), b = random_buffer(size_t(P) * N, 2);
  std::vector<float> c(size_t(M) * N);
  for (auto _ : state) {
    if (bf16) kn::bgemm(M, N, P, a.data(), P, 1, b.data(), N, c.data(), N, false);
    else kn::sgemm(M, N, P, a.data(), P, 1, b.data(), N, c.data(), N, false);
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["GFLOPS"] = benchmark::Counter(2.0 * M * N * P * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

int main(int argc, char** argv) {
  for (const auto& [M, N, P] : {std::tuple{64, 1792, 512}, std::tuple{128, 896, 1024}, std::tuple{512, 64, 1792}})
    for (bool bf16 : {false, true})
      benchmark::RegisterBenchmark(("TileGemm/" + std::string(bf16 ? "bgemm" : "sgemm") + "/" + std::to_string(M) + "x" +
                                    std::to_string(N) + "x" + std::to_string(P))
                                       .c_str(),
                                   bm_tile_gemm, M, N, P, bf16)
          ->UseRealTime();
  benchmark::RegisterBenchmark("EigenSgemm", bm_eigen_gemm)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime();
  for (const Layer& l : ginnet_layers()) {
    auto reg = [&](const std::string& what, int batch, bool train, ConvAlgo algo) {
      benchmark::RegisterBenchmark((l.name + "/" + what).c_str(), bm_layer, l, batch, train, algo,
                                   kn::ConvPrecision::fp32)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    };
    // bf16 (ConvPrecision::bf16): every layer through the bf16 GEMM, and Auto's choice.
    auto reg_bf16 = [&](const std::string& what, int batch, bool train, ConvAlgo algo) {
      benchmark::RegisterBenchmark((l.name + "/" + what).c_str(), bm_layer, l, batch, train, algo,
                                   kn::ConvPrecision::bf16)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    };
    reg_bf16("train/b8/bf16", 8, true, ConvAlgo::Auto);
    reg_bf16("train/b8/gemm_bf16", 8, true, ConvAlgo::Gemm);
    reg_bf16("fwd/b1/bf16", 1, false, ConvAlgo::Auto);
    reg_bf16("fwd/b1/gemm_bf16", 1, false, ConvAlgo::Gemm);
    if (kn::fft_supports(l.g) && l.g.kH >= 3) {  // stride-1 layers FFT can run: FFT in bf16, for Auto's margin
      reg_bf16("train/b8/fft_bf16", 8, true, ConvAlgo::Fft);
      reg_bf16("fwd/b1/fft_bf16", 1, false, ConvAlgo::Fft);
    }
    reg("fwd/b8", 8, false, ConvAlgo::Auto);
    reg("train/b8", 8, true, ConvAlgo::Auto);
    reg("fwd/b1", 1, false, ConvAlgo::Auto);
    if (kn::fft_supports(l.g) && l.g.kH >= 7) {  // the 9x9 layers: also the GEMM path, for the ratio
      reg("fwd/b8/gemm", 8, false, ConvAlgo::Gemm);
      reg("train/b8/gemm", 8, true, ConvAlgo::Gemm);
    }
  }
  benchmark::RegisterBenchmark("GinnetAllConvs/train/b8", bm_ginnet_convs, 8, true, kn::ConvPrecision::fp32)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("GinnetAllConvs/infer/b1", bm_ginnet_convs, 1, false, kn::ConvPrecision::fp32)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("GinnetAllConvs/train/b8/bf16", bm_ginnet_convs, 8, true, kn::ConvPrecision::bf16)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("GinnetAllConvs/infer/b1/bf16", bm_ginnet_convs, 1, false, kn::ConvPrecision::bf16)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("EigenSgemm", bm_eigen_gemm)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
