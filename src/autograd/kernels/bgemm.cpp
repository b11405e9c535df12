// bf16 GEMM: operands packed to pair-interleaved bfloat16, 8 x 48 blocks of C in 24 vdpbf16ps accumulators.
#include "autograd/kernels/bgemm.h"

#include <cpuid.h>
#include <immintrin.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "autograd/kernels/bf16_pairs.h"
#include "common/check.h"

namespace grasp::kernels {
namespace {

constexpr int kMR = 8;    // rows of C per microkernel
constexpr int kNV = 3;    // vectors of 16 columns per microkernel
constexpr int kKC = 256;  // depth per pass (128 pairs): a 48-column B strip is 24 KB (L1)

bool cpuid_has_bf16() {
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return false;  // OSXSAVE
  unsigned lo = 0, hi = 0;
  __asm__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  if ((lo & 0xE6u) != 0xE6u) return false;  // XMM, YMM, opmask, ZMM_Hi256, Hi16_ZMM state saved by the OS
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
  const unsigned max_subleaf = a;
  const bool f_bw_vl = (b >> 16 & 1u) && (b >> 30 & 1u) && (b >> 31 & 1u);
  if (!f_bw_vl || max_subleaf < 1) return false;
  __get_cpuid_count(7, 1, &a, &b, &c, &d);
  return a >> 5 & 1u;  // AVX512_BF16
}

// Thread-local pack buffers, grown on demand (bgemm runs inside the conv kernels' parallel loops).
template <typename T>
T* grow(std::vector<T>& v, size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

// Packs rows [0, kc) of B (row p at b + p * ldb) and columns [0, nv * 16) of which `cols` are valid
// (the rest zero) into dst[kc/2 rounded up][nv * 16][2].
GRASP_BF16_TARGET void pack_b_strip(const float* b, ptrdiff_t ldb, int kc, int nv, int cols, uint16_t* dst) {
  for (int p = 0; p < kc; p += 2) {
    const float* r0 = b + p * ldb;
    const float* r1 = r0 + ldb;
    const bool second = p + 1 < kc;
    for (int v = 0; v < nv; ++v) {
      const int n = std::clamp(cols - 16 * v, 0, 16);
      __m512 x0, x1;
      if (n == 16) {
        x0 = _mm512_loadu_ps(r0 + 16 * v);
        x1 = second ? _mm512_loadu_ps(r1 + 16 * v) : _mm512_setzero_ps();
      } else {
        const __mmask16 m = __mmask16((1u << n) - 1u);
        x0 = _mm512_maskz_loadu_ps(m, r0 + 16 * v);
        x1 = second ? _mm512_maskz_loadu_ps(m, r1 + 16 * v) : _mm512_setzero_ps();
      }
      _mm512_storeu_si512(dst, interleave_rows(x0, x1));
      dst += 32;
    }
  }
}

// 32 depth values of one A row (n valid, the rest zero) as 16 bf16 pairs, pair q in dword q.
GRASP_BF16_TARGET inline __m512i a_row_pairs(const float* a, ptrdiff_t a_p, int n) {
  __m512 lo, hi;
  if (a_p == 1 && n == 32) {
    lo = _mm512_loadu_ps(a);
    hi = _mm512_loadu_ps(a + 16);
  } else if (a_p == 1) {
    lo = _mm512_maskz_loadu_ps(__mmask16((1u << std::min(n, 16)) - 1u), a);
    hi = _mm512_maskz_loadu_ps(__mmask16((1u << std::max(n - 16, 0)) - 1u), a + 16);
  } else {
    alignas(64) float t[32] = {};
    for (int k = 0; k < n; ++k) t[k] = a[k * a_p];
    lo = _mm512_load_ps(t);
    hi = _mm512_load_ps(t + 16);
  }
  return (__m512i)_mm512_cvtne2ps_pbh(hi, lo);  // halfword k = depth k: dword q = (2q, 2q + 1)
}

// Packs rows [0, mr) and depth [0, kc) of A into dst[kc/2 rounded up][mr] dwords (each a bf16 pair
// along p), 8 rows x 16 pairs at a time through an in-register transpose.
GRASP_BF16_TARGET void pack_a_block(const float* a, ptrdiff_t a_i, ptrdiff_t a_p, int mr, int kc, uint32_t* dst) {
  const __m512i lanes_01 = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
  const __m512i lanes_23 = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
  const __mmask8 rows = __mmask8((1u << mr) - 1u);
  for (int p0 = 0; p0 < kc; p0 += 32) {
    const int n = std::min(32, kc - p0), nq = (n + 1) / 2;
    __m512i r[8];
    for (int i = 0; i < 8; ++i) r[i] = i < mr ? a_row_pairs(a + i * a_i + p0 * a_p, a_p, n) : _mm512_setzero_si512();
    // 8 rows x 16 dwords -> 16 pairs x 8 rows: u[k] (rows 0-3) and u[4 + k] (rows 4-7) hold pair
    // 4L + k in 128-bit lane L.
    __m512i t[8], u[8];
    for (int h = 0; h < 2; ++h) {
      const __m512i* s = r + 4 * h;
      t[4 * h + 0] = _mm512_unpacklo_epi32(s[0], s[1]);
      t[4 * h + 1] = _mm512_unpackhi_epi32(s[0], s[1]);
      t[4 * h + 2] = _mm512_unpacklo_epi32(s[2], s[3]);
      t[4 * h + 3] = _mm512_unpackhi_epi32(s[2], s[3]);
      u[4 * h + 0] = _mm512_unpacklo_epi64(t[4 * h + 0], t[4 * h + 2]);
      u[4 * h + 1] = _mm512_unpackhi_epi64(t[4 * h + 0], t[4 * h + 2]);
      u[4 * h + 2] = _mm512_unpacklo_epi64(t[4 * h + 1], t[4 * h + 3]);
      u[4 * h + 3] = _mm512_unpackhi_epi64(t[4 * h + 1], t[4 * h + 3]);
    }
    uint32_t* d = dst + (p0 / 2) * mr;
    for (int k = 0; k < 4; ++k) {
      const __m512i q01 = _mm512_permutex2var_epi64(u[k], lanes_01, u[4 + k]);  // pairs k, 4 + k
      const __m512i q23 = _mm512_permutex2var_epi64(u[k], lanes_23, u[4 + k]);  // pairs 8 + k, 12 + k
      const __m256i pair[4] = {_mm512_castsi512_si256(q01), _mm512_extracti64x4_epi64(q01, 1),
                               _mm512_castsi512_si256(q23), _mm512_extracti64x4_epi64(q23, 1)};
      for (int g = 0; g < 4; ++g) {
        const int q = 4 * g + k;
        if (q >= nq) continue;
        if (mr == 8) _mm256_storeu_si256(reinterpret_cast<__m256i*>(d + q * 8), pair[g]);
        else _mm256_mask_storeu_epi32(d + q * mr, rows, pair[g]);
      }
    }
  }
}

// MR x (NV * 16) block of C over kq pairs: a[q][MR] dwords, b[q][NV * 16][2]. Full: every vector is
// whole; otherwise the last holds `tail` (1..15) valid columns.
template <int MR, int NV, bool Full>
GRASP_BF16_TARGET void micro(int kq, const uint32_t* a, const uint16_t* b, float* c, ptrdiff_t ldc, bool accumulate,
                             int tail) {
  const __mmask16 last = Full ? __mmask16(0xFFFF) : __mmask16((1u << tail) - 1u);
  __m512 acc[MR][NV];
  for (int i = 0; i < MR; ++i)
    for (int v = 0; v < NV; ++v) {
      const float* ci = c + i * ldc + v * 16;
      acc[i][v] = !accumulate                 ? _mm512_setzero_ps()
                  : (Full || v + 1 < NV)      ? _mm512_loadu_ps(ci)
                                              : _mm512_maskz_loadu_ps(last, ci);
    }
  for (int q = 0; q < kq; ++q) {
    __m512bh bv[NV];
    for (int v = 0; v < NV; ++v) bv[v] = (__m512bh)_mm512_loadu_si512(b + (q * NV + v) * 32);
    for (int i = 0; i < MR; ++i) {
      const __m512bh av = (__m512bh)_mm512_set1_epi32(int(a[q * MR + i]));
      for (int v = 0; v < NV; ++v) acc[i][v] = _mm512_dpbf16_ps(acc[i][v], av, bv[v]);
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int v = 0; v < NV; ++v) {
      float* ci = c + i * ldc + v * 16;
      if (Full || v + 1 < NV) _mm512_storeu_ps(ci, acc[i][v]);
      else _mm512_mask_storeu_ps(ci, last, acc[i][v]);
    }
}

using MicroFn = void (*)(int, const uint32_t*, const uint16_t*, float*, ptrdiff_t, bool, int);

template <int MR, bool Full>
constexpr MicroFn micro_for(int nv) {
  return nv == 1 ? &micro<MR, 1, Full> : nv == 2 ? &micro<MR, 2, Full> : &micro<MR, 3, Full>;
}

template <bool Full>
MicroFn micro_fn(int mr, int nv) {
  switch (mr) {
    case 1: return micro_for<1, Full>(nv);
    case 2: return micro_for<2, Full>(nv);
    case 3: return micro_for<3, Full>(nv);
    case 4: return micro_for<4, Full>(nv);
    case 5: return micro_for<5, Full>(nv);
    case 6: return micro_for<6, Full>(nv);
    case 7: return micro_for<7, Full>(nv);
    default: return micro_for<8, Full>(nv);
  }
}

GRASP_BF16_TARGET void round_block(const float* x, uint16_t* y, int n) {
  const __mmask16 m0 = __mmask16((1u << std::min(n, 16)) - 1u), m1 = __mmask16((1u << std::max(n - 16, 0)) - 1u);
  const __m512 lo = _mm512_maskz_loadu_ps(m0, x), hi = _mm512_maskz_loadu_ps(m1, x + 16);
  _mm512_mask_storeu_epi16(y, __mmask32((uint64_t(1) << n) - 1u), (__m512i)_mm512_cvtne2ps_pbh(hi, lo));
}

}  // namespace

bool cpu_has_bf16() {
  static const bool hardware = cpuid_has_bf16();
  const char* pretend = std::getenv("GRASP_PRETEND_NO_BF16");
  if (pretend && *pretend && std::strcmp(pretend, "0") != 0) return false;
  return hardware;
}

float bf16_to_float(uint16_t bits) {
  const uint32_t u = uint32_t(bits) << 16;
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

void round_to_bf16(const float* x, uint16_t* y, size_t n) {
  GRASP_CHECK(cpu_has_bf16(), "round_to_bf16: this CPU has no AVX512_BF16");
  for (size_t i = 0; i < n; i += 32) round_block(x + i, y + i, int(std::min<size_t>(32, n - i)));
}

namespace {
std::atomic<uint64_t> g_bgemm_calls{0};
}  // namespace

uint64_t bgemm_calls() { return g_bgemm_calls.load(std::memory_order_relaxed); }

namespace {

// B as dense float rows (row p at b + p * ldb): pack_b_strip.
struct DenseB {
  const float* b;
  ptrdiff_t ldb;
  GRASP_BF16_TARGET void pack(int p0, int kc, int j0, int nv, int cols, uint16_t* dst) const {
    pack_b_strip(b + p0 * ldb + j0, ldb, kc, nv, cols, dst);
  }
};

// B as an implicit im2col (Im2colB): each vector of 16 columns is one or two runs of pixels along
// output rows, each run 2 x its length consecutive floats of one input row, loaded (masked where
// the run leaves the image) and rounded to bf16 pairs in one instruction. What depends only on the
// column (the runs, their load offsets and masks per kernel column, their input rows per kernel
// row) is worked out once per strip; the depth loop steps (ci, kh, kw) without dividing.
struct ImplicitB {
  const Im2colB& g;
  static constexpr int kMaxK = 16;  // kH and kW up to this; larger kernels take the per-lane path
  GRASP_BF16_TARGET void pack(int p0, int kc, int j0, int nv, int cols, uint16_t* dst) const {
    struct Run {
      int row[kMaxK];        // per kh: offset of the input row in the plane, -1 outside the image
      int shift[kMaxK / 2];  // per kw / 2: float f of the vector reads row[f + shift]
      __mmask16 lo[kMaxK / 2], hi[kMaxK / 2];
    };
    struct Vec {
      Run run[2];
      int runs = 0;
      bool slow = false;  // 16 columns over more than two output rows (Wo < 16), or a large kernel
    } vs[kNV];
    const bool small_kernel = g.kH <= kMaxK && g.kW <= kMaxK;
    for (int v = 0; v < nv; ++v) {
      Vec& d = vs[v];
      const int n = std::clamp(cols - 16 * v, 0, 16);
      int lane = 0, j = j0 + 16 * v;
      while (lane < n && d.runs < 2 && small_kernel) {
        Run& r = d.run[d.runs++];
        const int oh = g.r0 + j / g.Wo, ow = j % g.Wo, lanes = std::min(n - lane, g.Wo - ow);
        for (int kh = 0; kh < g.kH; ++kh) {
          const int ih = 2 * oh - g.pad_h + kh;
          r.row[kh] = ih >= 0 && ih < g.H ? ih * g.W : -1;
        }
        for (int e = 0; e < g.kW / 2; ++e) {
          const int shift = 2 * (ow - lane) - g.pad_w + 2 * e;
          const int f0 = std::max(2 * lane, -shift), f1 = std::min(2 * (lane + lanes), g.W - shift);
          const uint64_t m = f1 > f0 ? ((uint64_t(1) << (f1 - f0)) - 1) << f0 : 0;  // f1 - f0 <= 32
          r.shift[e] = shift, r.lo[e] = __mmask16(m), r.hi[e] = __mmask16(m >> 16);
        }
        lane += lanes, j += lanes;
      }
      d.slow = lane < n;
    }
    int kw = p0 % g.kW, kh = p0 / g.kW % g.kH, ci = p0 / (g.kW * g.kH);  // p0 even, kW even: kw even
    for (int p = p0; p < p0 + kc; p += 2, dst += 32 * nv) {
      const float* plane = g.x + size_t(ci) * g.H * g.W;
      for (int v = 0; v < nv; ++v) {
        const Vec& d = vs[v];
        __m512 lo = _mm512_setzero_ps(), hi = _mm512_setzero_ps();
        if (d.slow) {
          alignas(64) float t[32] = {};
          const int n = std::clamp(cols - 16 * v, 0, 16);
          for (int l = 0; l < n; ++l) {
            const int j = j0 + 16 * v + l, oh = g.r0 + j / g.Wo, ow = j % g.Wo;
            const int ih = 2 * oh - g.pad_h + kh, iw = 2 * ow - g.pad_w + kw;
            if (ih < 0 || ih >= g.H) continue;
            for (int e = 0; e < 2; ++e)
              if (iw + e >= 0 && iw + e < g.W) t[2 * l + e] = plane[size_t(ih) * g.W + iw + e];
          }
          lo = _mm512_load_ps(t), hi = _mm512_load_ps(t + 16);
        } else {
          for (int ri = 0; ri < d.runs; ++ri) {
            const Run& r = d.run[ri];
            if (r.row[kh] < 0) continue;
            const int e = kw / 2;
            const float* at = plane + r.row[kh] + r.shift[e];
            if (r.lo[e] == 0xFFFF) lo = _mm512_loadu_ps(at);
            else if (r.lo[e]) lo = _mm512_mask_loadu_ps(lo, r.lo[e], at);
            if (r.hi[e] == 0xFFFF) hi = _mm512_loadu_ps(at + 16);
            else if (r.hi[e]) hi = _mm512_mask_loadu_ps(hi, r.hi[e], at + 16);
          }
        }
        // halfword f = bf16 of float f: dword l = (kw, kw + 1) of lane l, the packed pair layout
        _mm512_storeu_si512(dst + 32 * v, (__m512i)_mm512_cvtne2ps_pbh(hi, lo));
      }
      if ((kw += 2) == g.kW) {
        kw = 0;
        if (++kh == g.kH) kh = 0, ++ci;
      }
    }
  }
};

template <typename B>
void bgemm_impl(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const B& b, float* c,
                ptrdiff_t ldc, bool accumulate) {
  g_bgemm_calls.fetch_add(1, std::memory_order_relaxed);
  if (M <= 0 || N <= 0) return;
  if (P <= 0) {
    if (!accumulate)
      for (int i = 0; i < M; ++i) std::fill(c + i * ldc, c + i * ldc + N, 0.0f);
    return;
  }
  thread_local std::vector<uint32_t> a_pack;
  thread_local std::vector<uint16_t> b_pack;
  const int blocks = (M + kMR - 1) / kMR;
  uint32_t* ap = grow(a_pack, size_t(blocks) * kMR * (kKC / 2));
  uint16_t* bp = grow(b_pack, size_t(kKC / 2) * kNV * 16 * 2);
  const int vectors = (N + 15) / 16, strips = (vectors + kNV - 1) / kNV;
  for (int p0 = 0; p0 < P; p0 += kKC) {
    const int kc = std::min(kKC, P - p0), kq = (kc + 1) / 2;
    const bool acc = accumulate || p0 > 0;
    // A[M, kc] -> per block of 8 rows [kq][mr] pairs (a block's rows stay together in L1).
    for (int blk = 0; blk < blocks; ++blk) {
      const int i0 = blk * kMR, mr = std::min(kMR, M - i0);
      pack_a_block(a + i0 * a_i + p0 * a_p, a_i, a_p, mr, kc, ap + size_t(blk) * kMR * kq);
    }
    // Column strips of at most kNV vectors, balanced as in sgemm; each packed once, used by every block.
    for (int s = 0, j0 = 0; s < strips; ++s) {
      const int nv = vectors / strips + (s < vectors % strips ? 1 : 0);
      const int nj = std::min(16 * nv, N - j0), tail = nj - 16 * (nv - 1);
      b.pack(p0, kc, j0, nv, nj, bp);
      for (int blk = 0; blk < blocks; ++blk) {
        const int i0 = blk * kMR, mr = std::min(kMR, M - i0);
        const MicroFn fn = tail == 16 ? micro_fn<true>(mr, nv) : micro_fn<false>(mr, nv);
        fn(kq, ap + size_t(blk) * kMR * kq, bp, c + i0 * ldc + j0, ldc, acc, tail);
      }
      j0 += nj;
    }
  }
}

}  // namespace

void bgemm(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const float* b, ptrdiff_t ldb,
           float* c, ptrdiff_t ldc, bool accumulate) {
  bgemm_impl(M, N, P, a, a_i, a_p, DenseB{b, ldb}, c, ldc, accumulate);
}

bool bgemm_im2col_supports(int stride_h, int stride_w, int kW) { return stride_h == 2 && stride_w == 2 && kW % 2 == 0; }

void bgemm_im2col_b(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const Im2colB& b, float* c,
                    ptrdiff_t ldc, bool accumulate) {
  GRASP_CHECK(b.kW % 2 == 0 && P == b.C * b.kH * b.kW, "bgemm_im2col_b: expected an even kernel width and P = C kH kW, got kW ",
              b.kW, ", P ", P);
  bgemm_impl(M, N, P, a, a_i, a_p, ImplicitB{b}, c, ldc, accumulate);
}

}  // namespace grasp::kernels
