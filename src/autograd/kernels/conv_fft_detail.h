// Internals of the FFT convolution path: tile geometry, cost model, spectral block layout and its complex GEMM.
#pragma once
#include <cstddef>

#include "autograd/kernels/conv.h"

namespace grasp::kernels::fft::detail {

// Spectra are stored in blocks of kLanes frequency bins: kLanes real parts, then kLanes
// imaginary parts (one AVX-512 register each), so the per-bin channel products vectorize over bins.
constexpr int kLanes = 16;
constexpr int kBlockFloats = 2 * kLanes;

// Overlap-save tiling of one stride-1 geometry: transforms of Th x Tw samples, each yielding
// Vh x Vw valid outputs (V = T - k + 1), tiles_h x tiles_w tiles per image.
struct Tiling {
  int Th = 0, Tw = 0, Vh = 0, Vw = 0, tiles_h = 0, tiles_w = 0;
  int tiles() const { return tiles_h * tiles_w; }
  int bins() const { return Th * (Tw / 2 + 1); }             // r2c output size
  int blocks() const { return (bins() + kLanes - 1) / kLanes; }
};

Tiling make_tiling(const ConvGeom& g, int Th, int Tw);
// The override in opt when set, else the cheapest tiling under the cost model.
Tiling pick_tiling(const ConvGeom& g, const Options& opt);
double cost_ns(const ConvGeom& g, const Tiling& t);

// On one block of bins: O[i][j] (+)= sum_k op(A[i][k]) * B[j][k] for i < M, j < N, k < K, with
// op = complex conjugate when conj_a. Every operand is a kBlockFloats-float block; the strides
// (a_i, a_k, ...) count blocks. accumulate=false overwrites O.
void complex_block_gemm(int M, int N, int K, bool conj_a, const float* A, ptrdiff_t a_i, ptrdiff_t a_k,
                        const float* B, ptrdiff_t b_j, ptrdiff_t b_k, float* O, ptrdiff_t o_i, ptrdiff_t o_j,
                        bool accumulate);

}  // namespace grasp::kernels::fft::detail
