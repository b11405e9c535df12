// bfloat16 GEMM with float32 accumulation (AVX512_BF16 vdpbf16ps) for the conv kernels' bf16 mode.
#pragma once
#include <cstddef>
#include <cstdint>

namespace grasp::kernels {

// True when this CPU (and the OS's saved register state) runs AVX512_BF16 with AVX512 F/BW/VL:
// cpuid leaf 7 subleaf 1 EAX bit 5. The environment variable GRASP_PRETEND_NO_BF16=1 makes it
// answer false (tests exercise the no-bf16 paths with it); read on every call.
bool cpu_has_bf16();

// The same contract as sgemm (sgemm.h): C[i][j] (+)= sum_p A(i, p) * B[p][j] for i < M, j < N,
// p < P, A(i, p) = a[i * a_i + p * a_p], B's row p at b + p * ldb, C's row i at c + i * ldc,
// accumulate=false overwrites C; single-threaded. The operands are rounded to bfloat16 (round to
// nearest even) and multiplied in pairs along p with float32 accumulation, so the result is the
// exact product of the rounded operands up to float32 summation order. Requires cpu_has_bf16().
// A is packed as [M/8][P/2][8][2] and B per 48-column strip as [P/2][48][2] bfloat16 (odd P padded
// with a zero row), 256 deep at a time.
void bgemm(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const float* b, ptrdiff_t ldb,
           float* c, ptrdiff_t ldc, bool accumulate);

// The B operand of a stride-2 convolution's forward GEMM read straight from its input image, an
// implicit im2col: B[k][j] = x[ci][ih][iw] for k = (ci * kH + kh) * kW + kw and tile column
// j = (oh - r0) * Wo + ow, ih = 2 * oh - pad_h + kh, iw = 2 * ow - pad_w + kw, 0 outside the
// image. With an even kW the bf16 pairs along k (kw, kw + 1) are neighbours in a row of x, so a
// packed vector of 16 columns is 32 consecutive floats of x: no column matrix is written or read.
struct Im2colB {
  const float* x;  // one image [C, H, W]
  int C, H, W, kH, kW, pad_h, pad_w, Wo, r0;
};
// True when bgemm_im2col_b runs this convolution: stride 2 both ways, an even kernel width.
bool bgemm_im2col_supports(int stride_h, int stride_w, int kW);
// bgemm (same contract and bits) with B given as an Im2colB of P = C * kH * kW rows.
void bgemm_im2col_b(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const Im2colB& b, float* c,
                    ptrdiff_t ldc, bool accumulate);

// y[i] = the bfloat16 bits of x[i] rounded to nearest even (vcvtne2ps2bf16: NaN stays a quiet NaN,
// input and output subnormals become signed zeros). Requires cpu_has_bf16().
// Calls of bgemm since the process started (benchmarks check that a bf16 case really ran on it).
uint64_t bgemm_calls();

void round_to_bf16(const float* x, uint16_t* y, size_t n);
// The float32 value of bfloat16 bits (exact).
float bf16_to_float(uint16_t bits);

}  // namespace grasp::kernels
