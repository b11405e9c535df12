// 16-float SIMD vector helpers (GCC vector extension; AVX-512 FMA when available) for the FFT conv path.
#pragma once
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

// Without AVX-512 GCC notes that 64-byte vector arguments change the ABI; these helpers are inline.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace grasp::kernels::fft::detail {

using vec = float __attribute__((vector_size(64), aligned(64)));

// Aligned load/store of 16 floats (every block and lane vector is 64-byte aligned).
inline vec load(const float* p) { return *reinterpret_cast<const vec*>(p); }
inline void store(float* p, vec v) { *reinterpret_cast<vec*>(p) = v; }
#if defined(__AVX512F__)
inline vec splat(float s) { return _mm512_set1_ps(s); }  // one vbroadcastss (vec{} + s adds a vaddss)
#else
inline vec splat(float s) { return vec{} + s; }
#endif
// Unaligned load/store of 16 floats.
inline vec loadu(const float* p) {
  vec v;
  __builtin_memcpy(&v, p, sizeof(v));
  return v;
}
inline void storeu(float* p, vec v) { __builtin_memcpy(p, &v, sizeof(v)); }

#if defined(__AVX512F__)
inline vec fmadd(vec a, vec b, vec c) { return _mm512_fmadd_ps(a, b, c); }   // a * b + c
inline vec fmsub(vec a, vec b, vec c) { return _mm512_fmsub_ps(a, b, c); }   // a * b - c
inline vec fnmadd(vec a, vec b, vec c) { return _mm512_fnmadd_ps(a, b, c); } // c - a * b
inline float hsum(vec a) { return _mm512_reduce_add_ps(a); }
#else
inline vec fmadd(vec a, vec b, vec c) { return a * b + c; }
inline vec fmsub(vec a, vec b, vec c) { return a * b - c; }
inline vec fnmadd(vec a, vec b, vec c) { return c - a * b; }
inline float hsum(vec a) {
  float s = 0.0f;
  for (int i = 0; i < 16; ++i) s += a[i];
  return s;
}
#endif

}  // namespace grasp::kernels::fft::detail

namespace grasp::kernels::fft::detail {

// In-place transpose of a 16 x 16 float matrix held as 16 row vectors.
inline void transpose16(vec r[16]) {
#if defined(__AVX512F__)
  __m512 t[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  // After these, r[4G + j] holds, in 128-bit lane L, rows 4G..4G+3 of column 4L + j.
  for (int g = 0; g < 4; ++g) {
    r[4 * g + 0] = _mm512_shuffle_ps(t[4 * g + 0], t[4 * g + 2], 0x44);
    r[4 * g + 1] = _mm512_shuffle_ps(t[4 * g + 0], t[4 * g + 2], 0xEE);
    r[4 * g + 2] = _mm512_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0x44);
    r[4 * g + 3] = _mm512_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0xEE);
  }
  for (int j = 0; j < 4; ++j) {
    const __m512 s0 = _mm512_shuffle_f32x4(r[j], r[4 + j], 0x44), s1 = _mm512_shuffle_f32x4(r[j], r[4 + j], 0xEE);
    const __m512 s2 = _mm512_shuffle_f32x4(r[8 + j], r[12 + j], 0x44), s3 = _mm512_shuffle_f32x4(r[8 + j], r[12 + j], 0xEE);
    t[j] = _mm512_shuffle_f32x4(s0, s2, 0x88);
    t[4 + j] = _mm512_shuffle_f32x4(s0, s2, 0xDD);
    t[8 + j] = _mm512_shuffle_f32x4(s1, s3, 0x88);
    t[12 + j] = _mm512_shuffle_f32x4(s1, s3, 0xDD);
  }
  for (int i = 0; i < 16; ++i) r[i] = t[i];
#else
  for (int i = 0; i < 16; ++i)
    for (int j = i + 1; j < 16; ++j) {
      const float a = r[i][j];
      r[i][j] = r[j][i];
      r[j][i] = a;
    }
#endif
}

// Loads p[i] for i in [lo, hi) and zero elsewhere (0 <= lo <= hi <= 16); p + i is only read inside the range.
inline vec load_range(const float* p, int lo, int hi) {
#if defined(__AVX512F__)
  if (lo == 0 && hi == 16) return _mm512_loadu_ps(p);  // masked loads are much slower on this CPU
  const __mmask16 m = __mmask16(((1u << hi) - 1u) & ~((1u << lo) - 1u));
  return _mm512_maskz_loadu_ps(m, p);
#else
  vec v = splat(0.0f);
  for (int i = lo; i < hi; ++i) v[i] = p[i];
  return v;
#endif
}

// v[i] * scale[i] in the lanes whose bit i of `bits` is set, 0 in the others (dropout's keep mask).
inline vec masked_scale(vec v, unsigned bits, vec scale) {
#if defined(__AVX512F__)
  return _mm512_maskz_mul_ps(__mmask16(bits), v, scale);
#else
  vec out = splat(0.0f);
  for (int i = 0; i < 16; ++i)
    if (bits >> i & 1u) out[i] = v[i] * scale[i];
  return out;
#endif
}

// Stores v[i] to p[i] for i in [0, n) (n <= 16).
inline void store_first(float* p, vec v, int n) {
#if defined(__AVX512F__)
  if (n == 16) return _mm512_storeu_ps(p, v);  // masked stores are much slower on this CPU
  _mm512_mask_storeu_ps(p, __mmask16((1u << n) - 1u), v);
#else
  for (int i = 0; i < n; ++i) p[i] = v[i];
#endif
}

}  // namespace grasp::kernels::fft::detail
