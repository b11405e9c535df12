// Radix-2 2-D FFTs on complex lane vectors (decimation in frequency forward, in time inverse, no reordering pass).
#include "autograd/kernels/lane_fft.h"

#include <algorithm>
#include <cmath>

#include "autograd/kernels/lane_vec.h"
#include "common/check.h"

namespace grasp::kernels::fft::detail {
namespace {

bool is_pow2(int n) { return n >= 1 && (n & (n - 1)) == 0; }

std::vector<int> bit_reversal(int n) {
  int bits = 0;
  while ((1 << bits) < n) ++bits;
  std::vector<int> pos(n);
  for (int i = 0; i < n; ++i) {
    int r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1) << (bits - 1 - b);
    pos[i] = r;
  }
  return pos;
}

void twiddles(int n, std::vector<float>& re, std::vector<float>& im) {
  re.resize(std::max(1, n / 2));
  im.resize(std::max(1, n / 2));
  for (int t = 0; t < n / 2; ++t) {
    const double a = -2.0 * M_PI * t / n;
    re[t] = float(std::cos(a));
    im[t] = float(std::sin(a));
  }
}

// Decimation-in-frequency butterfly on `count` consecutive blocks: a += b, b = (a - b) * w.
template <bool Trivial>
inline void dif_butterfly(float* pa, float* pb, int count, float wr, float wi) {
  const vec vwr = splat(wr), vwi = splat(wi);
  for (int c = 0; c < count; ++c, pa += kBlockFloats, pb += kBlockFloats) {
    const vec ar = load(pa), ai = load(pa + kLanes), br = load(pb), bi = load(pb + kLanes);
    store(pa, ar + br);
    store(pa + kLanes, ai + bi);
    const vec dr = ar - br, di = ai - bi;
    if constexpr (Trivial) {
      store(pb, dr);
      store(pb + kLanes, di);
    } else {
      store(pb, fmsub(dr, vwr, di * vwi));
      store(pb + kLanes, fmadd(dr, vwi, di * vwr));
    }
  }
}

// Decimation-in-time butterfly with the conjugate twiddle: t = b * conj(w), a += t, b = a - t.
template <bool Trivial>
inline void dit_butterfly(float* pa, float* pb, int count, float wr, float wi) {
  const vec vwr = splat(wr), vwi = splat(wi);
  for (int c = 0; c < count; ++c, pa += kBlockFloats, pb += kBlockFloats) {
    const vec ar = load(pa), ai = load(pa + kLanes), br = load(pb), bi = load(pb + kLanes);
    vec tr = br, ti = bi;
    if constexpr (!Trivial) {
      tr = fmadd(br, vwr, bi * vwi);
      ti = fmsub(bi, vwr, br * vwi);
    }
    store(pa, ar + tr);
    store(pa + kLanes, ai + ti);
    store(pb, ar - tr);
    store(pb + kLanes, ai - ti);
  }
}

// One 1-D transform of n points spaced `stride` floats apart, applied to `count` adjacent blocks
// at each point (a strip of columns for the column pass, one block for the row pass).
void dif_1d(float* x, ptrdiff_t stride, int n, int count, const float* twr, const float* twi) {
  for (int len = n; len >= 2; len >>= 1) {
    const int half = len >> 1, step = n / len;
    for (int s = 0; s < n; s += len) {
      dif_butterfly<true>(x + s * stride, x + (s + half) * stride, count, 1.0f, 0.0f);
      for (int j = 1; j < half; ++j)
        dif_butterfly<false>(x + (s + j) * stride, x + (s + j + half) * stride, count, twr[j * step], twi[j * step]);
    }
  }
}

void dit_1d(float* x, ptrdiff_t stride, int n, int count, const float* twr, const float* twi) {
  for (int len = 2; len <= n; len <<= 1) {
    const int half = len >> 1, step = n / len;
    for (int s = 0; s < n; s += len) {
      dit_butterfly<true>(x + s * stride, x + (s + half) * stride, count, 1.0f, 0.0f);
      for (int j = 1; j < half; ++j)
        dit_butterfly<false>(x + (s + j) * stride, x + (s + j + half) * stride, count, twr[j * step], twi[j * step]);
    }
  }
}

// Columns per strip of the column pass: the strip (Th rows) stays within ~24 KB of L1.
int strip_width(int Th, int Tw) { return std::clamp(192 / std::max(Th, 1), 1, Tw); }

}  // namespace

LaneFft::LaneFft(int Th, int Tw) : Th_(Th), Tw_(Tw), row_blocks_(Tw + 1) {
  GRASP_CHECK(is_pow2(Th) && is_pow2(Tw) && Tw >= 2, "lane fft: expected power-of-two tile sizes (width >= 2), got ",
              Th, "x", Tw);
  twiddles(Th, twr_h_, twi_h_);
  twiddles(Tw, twr_w_, twi_w_);
  pos_h_ = bit_reversal(Th);
  pos_w_ = bit_reversal(Tw);
}

void LaneFft::forward(float* work) const {
  const ptrdiff_t rf = row_floats();
  for (int r = 0; r < Th_; ++r) dif_1d(work + r * rf, kBlockFloats, Tw_, 1, twr_w_.data(), twi_w_.data());
  const int sw = strip_width(Th_, Tw_);
  for (int c0 = 0; c0 < Tw_; c0 += sw)
    dif_1d(work + ptrdiff_t(c0) * kBlockFloats, rf, Th_, std::min(sw, Tw_ - c0), twr_h_.data(), twi_h_.data());
}

void LaneFft::inverse(float* work) const {
  const ptrdiff_t rf = row_floats();
  const int sw = strip_width(Th_, Tw_);
  for (int c0 = 0; c0 < Tw_; c0 += sw)
    dit_1d(work + ptrdiff_t(c0) * kBlockFloats, rf, Th_, std::min(sw, Tw_ - c0), twr_h_.data(), twi_h_.data());
  for (int r = 0; r < Th_; ++r) dit_1d(work + r * rf, kBlockFloats, Tw_, 1, twr_w_.data(), twi_w_.data());
}

void LaneFft::split(const float* work, LaneSpectrum a, LaneSpectrum b, float scale) const {
  const int hw = Tw_ / 2 + 1;
  const vec h = splat(0.5f * scale);
  for (int u = 0; u < Th_; ++u) {
    for (int v = 0; v < hw; ++v) {
      const auto [p, q] = split_sources(work, u, v);
      const vec pr = load(p), pi = load(p + kLanes), nr = load(q), ni = load(q + kLanes);
      const ptrdiff_t bin = ptrdiff_t(u) * hw + v;
      // A = (Z[k] + conj Z[-k]) / 2, B = (Z[k] - conj Z[-k]) / 2i.
      store(a.re + bin * a.stride, (pr + nr) * h);
      store(a.im + bin * a.stride, (pi - ni) * h);
      if (b.re) {
        store(b.re + bin * b.stride, (pi + ni) * h);
        store(b.im + bin * b.stride, (nr - pr) * h);
      }
    }
  }
}

void LaneFft::merge(float* work, ConstLaneSpectrum a, ConstLaneSpectrum b) const {
  const ptrdiff_t rf = row_floats();
  const int hw = Tw_ / 2 + 1;
  const vec zero = splat(0.0f);
  for (int u = 0; u < Th_; ++u) {
    float* row = work + pos_h_[u] * rf;
    const int un = (Th_ - u) & (Th_ - 1);
    for (int v = 0; v < Tw_; ++v) {
      // Bins past Tw/2 come from the Hermitian symmetry X[k] = conj X[-k] of a real tile.
      const bool upper = v >= hw;
      const ptrdiff_t bin = upper ? ptrdiff_t(un) * hw + (Tw_ - v) : ptrdiff_t(u) * hw + v;
      const vec ar = load(a.re + bin * a.stride), ai0 = load(a.im + bin * a.stride);
      const vec br = b.re ? load(b.re + bin * b.stride) : zero, bi0 = b.re ? load(b.im + bin * b.stride) : zero;
      const vec ai = upper ? zero - ai0 : ai0, bi = upper ? zero - bi0 : bi0;
      float* z = row + ptrdiff_t(pos_w_[v]) * kBlockFloats;
      store(z, ar - bi);  // Z = A + i B
      store(z + kLanes, ai + br);
    }
  }
}

}  // namespace grasp::kernels::fft::detail
