// bgemm (bf16 products, fp32 accumulation) against float64 products of the rounded and unrounded operands; bf16 rounding.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/sgemm.h"
#include "support/gemm_case.h"

namespace grasp::kernels {
namespace {

#define SKIP_WITHOUT_BF16() \
  if (!cpu_has_bf16()) GTEST_SKIP() << "this CPU has no AVX512_BF16 (vdpbf16ps): the bf16 GEMM cannot run here"

uint32_t bits_of(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}
float float_of(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

// The oracle: round to nearest even on the bit pattern (finite normal values only).
float rne_bf16(float f) {
  const uint32_t u = bits_of(f);
  return float_of((u + 0x7FFFu + ((u >> 16) & 1u)) & 0xFFFF0000u);
}

constexpr double kU32 = 1.0 / (1 << 24);  // float32 unit roundoff
constexpr double kU16 = 1.0 / (1 << 8);   // bfloat16 unit roundoff (8 significant bits)

using Case = grasp::testing::GemmCase;

struct Errors {
  double vs_rounded = 0, vs_exact = 0;  // max |c - ref| / bound scale, see below
};

// Runs bgemm on random operands; returns the largest error relative to sum_p |A(i,p) B(p,j)| (+ |C|)
// against the float64 product of the bf16-rounded operands and of the float32 operands.
Errors run_case(const Case& cs, unsigned seed) {
  auto [ldb, ldc, a_i, a_p, a, b, c] = grasp::testing::random_gemm_operands(cs, seed);  // padded strides
  const std::vector<float> c0 = c;
  bgemm(cs.M, cs.N, cs.P, a.data(), a_i, a_p, b.data(), ldb, c.data(), ldc, cs.accumulate);
  Errors e;
  for (int i = 0; i < cs.M; ++i)
    for (int j = 0; j < ldc; ++j) {
      const size_t k = size_t(i) * ldc + j;
      if (j >= cs.N) {  // outside the N columns nothing is written
        EXPECT_EQ(bits_of(c[k]), bits_of(c0[k])) << "wrote past column N at row " << i << " column " << j;
        continue;
      }
      double rounded = cs.accumulate ? c0[k] : 0.0, exact = rounded, scale = std::abs(rounded);
      for (int p = 0; p < cs.P; ++p) {
        const float x = a[i * a_i + p * a_p], y = b[size_t(p) * ldb + j];
        rounded += double(rne_bf16(x)) * rne_bf16(y);
        exact += double(x) * y;
        scale += std::abs(double(x) * y);
      }
      scale = std::max(scale, 1e-30);
      e.vs_rounded = std::max(e.vs_rounded, std::abs(c[k] - rounded) / scale);
      e.vs_exact = std::max(e.vs_exact, std::abs(c[k] - exact) / scale);
    }
  return e;
}

std::vector<Case> cases() {
  std::vector<Case> v;
  for (int M : {1, 3, 8, 13, 33})
    for (int N : {1, 15, 16, 17, 47, 48, 49, 100})
      for (int P : {1, 2, 7, 31, 32, 33, 128, 255, 256, 257, 300}) {
        v.push_back({M, N, P, false, false});
        v.push_back({M, N, P, true, true});
      }
  return v;
}

// Only the float32 summation order differs from the float64 product of the rounded operands:
// each of the P accumulations (two per pair: vdpbf16ps rounds after each product) adds at most one
// float32 rounding of the running sum.
TEST(Bgemm, MatchesFloat64ProductOfRoundedOperands) {
  SKIP_WITHOUT_BF16();
  unsigned seed = 1;
  for (const Case& cs : cases()) {
    SCOPED_TRACE(::testing::Message() << "M" << cs.M << " N" << cs.N << " P" << cs.P << " aT" << cs.a_transposed
                                      << " acc" << cs.accumulate);
    const Errors e = run_case(cs, seed++);
    EXPECT_LE(e.vs_rounded, (cs.P + 1) * kU32) << "relative to sum |a b|";
    EXPECT_LE(e.vs_rounded, 1e-5);
  }
}

// Against the unrounded operands the error is bf16's: each product is off by at most 2u + u^2.
// The bound is not vacuous: sgemm on the same operands is far inside it, and bgemm is well outside
// sgemm's accuracy (its operands really are rounded).
TEST(Bgemm, WithinBf16BoundOfFloat32Product) {
  SKIP_WITHOUT_BF16();
  const double bound = 2 * kU16 + kU16 * kU16 + 301 * kU32;
  double worst = 0;
  unsigned seed = 1000;
  for (const Case& cs : cases()) {
    SCOPED_TRACE(::testing::Message() << "M" << cs.M << " N" << cs.N << " P" << cs.P);
    const Errors e = run_case(cs, seed++);
    EXPECT_LE(e.vs_exact, bound);
    worst = std::max(worst, e.vs_exact);
  }
  EXPECT_GT(worst, 0.05 * kU16) << "bgemm is as accurate as float32: its operands were not rounded to bf16";
  // sgemm on one of the shapes, for scale.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const int M = 13, N = 49, P = 300;
  std::vector<float> a(size_t(M) * P), b(size_t(P) * N), c(size_t(M) * N);
  for (auto* v : {&a, &b})
    for (auto& x : *v) x = u(rng);
  sgemm(M, N, P, a.data(), P, 1, b.data(), N, c.data(), N, false);
  double sg = 0;
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j) {
      double exact = 0, scale = 0;
      for (int p = 0; p < P; ++p) exact += double(a[i * P + p]) * b[p * N + j], scale += std::abs(double(a[i * P + p]) * b[p * N + j]);
      sg = std::max(sg, std::abs(c[i * N + j] - exact) / scale);
    }
  EXPECT_LT(sg, bound / 100) << "float32 is much tighter than the bf16 bound";
}

TEST(Bgemm, ZeroDepthOverwritesOrKeeps) {
  SKIP_WITHOUT_BF16();
  std::vector<float> c(6, 2.0f);
  bgemm(2, 3, 0, nullptr, 1, 1, nullptr, 3, c.data(), 3, true);
  EXPECT_EQ(c[4], 2.0f);
  bgemm(2, 3, 0, nullptr, 1, 1, nullptr, 3, c.data(), 3, false);
  EXPECT_EQ(c[4], 0.0f);
}

// Operands that are exactly bf16 give the exact product whatever the order (small integers).
TEST(Bgemm, ExactOnBf16Integers) {
  SKIP_WITHOUT_BF16();
  const int M = 9, N = 33, P = 37;
  std::vector<float> a(size_t(M) * P), b(size_t(P) * N), c(size_t(M) * N);
  for (size_t i = 0; i < a.size(); ++i) a[i] = float(int(i % 7) - 3);
  for (size_t i = 0; i < b.size(); ++i) b[i] = float(int(i % 5) - 2);
  bgemm(M, N, P, a.data(), P, 1, b.data(), N, c.data(), N, false);
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j) {
      double s = 0;
      for (int p = 0; p < P; ++p) s += double(a[i * P + p]) * b[p * N + j];
      ASSERT_EQ(c[i * N + j], float(s)) << "row " << i << " column " << j;
    }
}

uint16_t round_one(float x) {
  uint16_t y = 0;
  round_to_bf16(&x, &y, 1);
  return y;
}

// The implicit im2col B (a stride-2 conv's input read in place) gives the bits of bgemm on the
// explicit column matrix: padding on every side, rows past the image, tiles starting mid-image,
// column vectors spanning two output rows and (Wo < 16) more, ragged strips, kernel widths 2 and 4.
TEST(Bgemm, ImplicitIm2colEqualsTheColumnMatrixBitForBit) {
  SKIP_WITHOUT_BF16();
  struct G {
    int C, H, W, kH, kW, pad, M, r0, rows;
  };
  unsigned seed = 70;
  for (const G& t : {G{3, 20, 20, 4, 4, 1, 8, 0, 10}, G{2, 29, 27, 4, 4, 2, 13, 3, 7}, G{4, 9, 9, 2, 2, 0, 5, 1, 3},
                     G{1, 64, 70, 3, 4, 1, 1, 0, 32}, G{5, 33, 225, 4, 4, 2, 16, 5, 9}, G{2, 12, 40, 4, 2, 1, 9, 0, 6}}) {
    SCOPED_TRACE(::testing::Message() << "C" << t.C << " " << t.H << "x" << t.W << " k" << t.kH << "x" << t.kW
                                      << " p" << t.pad << " rows " << t.r0 << "+" << t.rows);
    std::mt19937 rng(seed++);
    std::uniform_real_distribution<float> u(-2.f, 2.f);
    const int Ho = (t.H + 2 * t.pad - t.kH) / 2 + 1, Wo = (t.W + 2 * t.pad - t.kW) / 2 + 1;
    const int rows = std::min(t.rows, Ho - t.r0), N = rows * Wo, P = t.C * t.kH * t.kW;
    ASSERT_GT(rows, 0);
    std::vector<float> x(size_t(t.C) * t.H * t.W), a(size_t(t.M) * P), col(size_t(P) * N, 0.f);
    for (auto& e : x) e = u(rng);
    for (auto& e : a) e = u(rng);
    for (int ci = 0; ci < t.C; ++ci)
      for (int kh = 0; kh < t.kH; ++kh)
        for (int kw = 0; kw < t.kW; ++kw)
          for (int j = 0; j < N; ++j) {
            const int oh = t.r0 + j / Wo, ow = j % Wo, ih = 2 * oh - t.pad + kh, iw = 2 * ow - t.pad + kw;
            if (ih >= 0 && ih < t.H && iw >= 0 && iw < t.W)
              col[size_t((ci * t.kH + kh) * t.kW + kw) * N + j] = x[(size_t(ci) * t.H + ih) * t.W + iw];
          }
    std::vector<float> want(size_t(t.M) * N), got(size_t(t.M) * N, std::nanf(""));
    bgemm(t.M, N, P, a.data(), P, 1, col.data(), N, want.data(), N, false);
    const Im2colB b{x.data(), t.C, t.H, t.W, t.kH, t.kW, t.pad, t.pad, Wo, t.r0};
    bgemm_im2col_b(t.M, N, P, a.data(), P, 1, b, got.data(), N, false);
    for (size_t k = 0; k < want.size(); ++k) ASSERT_EQ(bits_of(got[k]), bits_of(want[k])) << "element " << k;
  }
  EXPECT_TRUE(bgemm_im2col_supports(2, 2, 4));
  EXPECT_FALSE(bgemm_im2col_supports(1, 1, 4));
  EXPECT_FALSE(bgemm_im2col_supports(2, 2, 3));
}

TEST(Bf16Rounding, NearestEvenTiesInfNan) {
  SKIP_WITHOUT_BF16();
  EXPECT_EQ(round_one(1.0f), 0x3F80);
  EXPECT_EQ(round_one(-2.5f), 0xC020);
  // Halfway between 1 (even) and 1 + 2^-7: down. Halfway between 1 + 2^-7 (odd) and 1 + 2^-6: up.
  EXPECT_EQ(round_one(1.0f + 0x1p-8f), 0x3F80);
  EXPECT_EQ(round_one(1.0f + 3 * 0x1p-8f), 0x3F82);
  EXPECT_EQ(round_one(-(1.0f + 0x1p-8f)), 0xBF80);
  // Just above / below a tie: nearest.
  EXPECT_EQ(round_one(1.0f + 0x1p-8f + 0x1p-20f), 0x3F81);
  EXPECT_EQ(round_one(1.0f + 3 * 0x1p-8f - 0x1p-20f), 0x3F81);
  // Truncation would give 0x3F80 here: 1 + 0.99 * 2^-7 rounds up.
  EXPECT_EQ(round_one(1.0f + 0x1.fcp-8f), 0x3F81);
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(round_one(inf), 0x7F80);
  EXPECT_EQ(round_one(-inf), 0xFF80);
  EXPECT_EQ(round_one(std::numeric_limits<float>::max()), 0x7F80) << "rounds up past the largest bf16";
  const uint16_t nan = round_one(std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(std::isnan(bf16_to_float(nan))) << std::hex << nan;
  // A signalling NaN whose payload sits in the low 16 bits must not round to infinity.
  const uint16_t snan = round_one(float_of(0x7F800001u));
  EXPECT_TRUE(std::isnan(bf16_to_float(snan))) << std::hex << snan;
  // vcvtne2ps2bf16 treats subnormal inputs as (signed) zero.
  EXPECT_EQ(round_one(1e-40f), 0x0000);
  EXPECT_EQ(round_one(-1e-40f), 0x8000);
  EXPECT_EQ(bf16_to_float(0x3F81), 1.0f + 0x1p-7f);
}

TEST(Bf16Rounding, ArraysWithTailsMatchScalarOracle) {
  SKIP_WITHOUT_BF16();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-100.0f, 100.0f);
  for (size_t n : {1, 15, 16, 31, 32, 33, 100}) {
    std::vector<float> x(n);
    for (auto& v : x) v = u(rng);
    std::vector<uint16_t> y(n + 4, 0xABCD);
    round_to_bf16(x.data(), y.data(), n);
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(bf16_to_float(y[i]), rne_bf16(x[i])) << "n " << n << " i " << i;
    for (size_t i = n; i < n + 4; ++i) ASSERT_EQ(y[i], 0xABCD) << "wrote past n = " << n;
  }
}

TEST(Bf16Cpu, PretendVariableHidesTheInstructions) {
  const char* old = std::getenv("GRASP_PRETEND_NO_BF16");
  ASSERT_EQ(old, nullptr) << "run this test without GRASP_PRETEND_NO_BF16";
  setenv("GRASP_PRETEND_NO_BF16", "1", 1);
  EXPECT_FALSE(cpu_has_bf16());
  unsetenv("GRASP_PRETEND_NO_BF16");
}

}  // namespace
}  // namespace grasp::kernels
