// Internals of the FFT convolution path: tile geometry, cost model and the per-bin channel products.
#pragma once
#include <cstddef>
#include <cstdint>

#include "autograd/kernels/conv.h"
#include "autograd/kernels/lane_fft.h"

namespace grasp::kernels::fft::detail {

// Overlap-save tiling of one stride-1 geometry: transforms of Th x Tw samples (powers of two),
// each yielding Vh x Vw valid outputs (V = T - k + 1), tiles_h x tiles_w tiles per image.
struct Tiling {
  int Th = 0, Tw = 0, Vh = 0, Vw = 0, tiles_h = 0, tiles_w = 0;
  int tiles() const { return tiles_h * tiles_w; }
  int bins() const { return Th * (Tw / 2 + 1); }  // half spectrum of a real tile
};

Tiling make_tiling(const ConvGeom& g, int Th, int Tw);
// Lane vectors of tiles per pass over the spectra: spectra of `channels` planes stay within a
// memory budget (opt.chunk_vectors overrides), at least one, at most `total`.
int chunk_vectors(const Tiling& t, int channels, int total, const Options& opt);
// The override in opt when set, else the cheapest tiling under the cost model.
Tiling pick_tiling(const ConvGeom& g, const Options& opt);
double cost_ns(const ConvGeom& g, const Tiling& t);

// Spectra of many tiles are stored per bin as blocks (complex lane vectors over 16 tiles); weight
// spectra per bin as planar scalars (re and im arrays indexed by co * C_in + ci).

// For one bin: O[i][j] = sum_k op(S[i][k]) * B[k][j] (op = conj when conj_s), i < M, j < N, k < K.
// S is scalar complex (s_re/s_im[i * s_i + k * s_k]); B and O are blocks with strides in blocks.
void scalar_block_gemm(int M, int N, int K, bool conj_s, const float* s_re, const float* s_im, ptrdiff_t s_i,
                       ptrdiff_t s_k, const float* B, ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i,
                       ptrdiff_t o_j);

// For one bin: O[i][j] (+)= sum_k sum_lanes conj(A[i][k]) * B[j][k]; A, B blocks, O scalar complex
// (o_re/o_im[i * o_i + j * o_j]). accumulate=false overwrites O.
void reduce_block_gemm(int M, int N, int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B,
                       ptrdiff_t b_j, ptrdiff_t b_k, float* o_re, float* o_im, ptrdiff_t o_i, ptrdiff_t o_j,
                       bool accumulate);

// The bf16 forms (ConvPrecision::bf16, cpu_has_bf16()): the spectra operands are bfloat16 pair blocks
// (PairSpectrum: kLanes dwords per block, strides in blocks), products on vdpbf16ps with float32
// accumulation, results float32 as above. scalar_pair_gemm is scalar_block_gemm with conj_s, S given
// as the two dword pairs of conj_weight_pairs.
void scalar_pair_gemm(int M, int N, int K, const uint32_t* s_re, const uint32_t* s_im, ptrdiff_t s_i, ptrdiff_t s_k,
                      const uint32_t* B, ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i, ptrdiff_t o_j);
void reduce_pair_gemm(int M, int N, int K, const uint32_t* A, ptrdiff_t a_i, ptrdiff_t a_k, const uint32_t* B,
                      ptrdiff_t b_j, ptrdiff_t b_k, float* o_re, float* o_im, ptrdiff_t o_i, ptrdiff_t o_j,
                      bool accumulate);
// For n scalars s = re + i im (n a multiple of kLanes): to_re = bf16 pairs (re, im) and to_im =
// (-im, re), so that a pair block b dotted with them gives re and im of conj(s) * b.
void conj_weight_pairs(const float* re, const float* im, size_t n, uint32_t* to_re, uint32_t* to_im);

}  // namespace grasp::kernels::fft::detail
