// 2-D FFTs of 32 real tiles at once: one tile per SIMD lane, two lane groups packed as one complex tile.
#pragma once
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace grasp::kernels::fft::detail {

// A lane vector is kLanes floats (one AVX-512 register); a complex lane vector ("block") is
// kLanes real parts followed by kLanes imaginary parts.
constexpr int kLanes = 16;
constexpr int kBlockFloats = 2 * kLanes;

// Half spectrum of one lane group: bin b's lane vectors at re + b * stride and im + b * stride.
struct LaneSpectrum {
  float* re = nullptr;
  float* im = nullptr;
  ptrdiff_t stride = 0;
};
struct ConstLaneSpectrum {
  const float* re = nullptr;  // null: the group is zero
  const float* im = nullptr;
  ptrdiff_t stride = 0;
};
// The same half spectrum in bfloat16 (ConvPrecision::bf16): bin b's kLanes (re, im) pairs at
// p + b * stride, one dword per lane (re in the low half), the operand layout of vdpbf16ps; and bin
// 0 (the tile's sum, real) also unrounded as a float32 block at dc.
struct PairSpectrum {
  uint32_t* p = nullptr;
  ptrdiff_t stride = 0;
  float* dc = nullptr;
};

// Transforms of Th x Tw tiles (powers of two). The work buffer holds Th x Tw complex lane
// vectors: lane l of the real parts is tile l of group A, of the imaginary parts tile l of group
// B. forward() leaves the 2-D DFT in bit-reversed order; split() turns it into the two half
// spectra (bins u * (Tw/2 + 1) + v for u < Th, v <= Tw/2, natural order). merge() and inverse()
// undo that: inverse() yields Th * Tw times the tiles (unnormalized).
class LaneFft {
 public:
  LaneFft(int Th, int Tw);
  int Th() const { return Th_; }
  int Tw() const { return Tw_; }
  int bins() const { return Th_ * (Tw_ / 2 + 1); }
  size_t work_floats() const { return size_t(Th_) * row_blocks_ * kBlockFloats; }
  // Floats between rows / columns of the work buffer, and the float of (r, c, part, lane).
  ptrdiff_t row_floats() const { return ptrdiff_t(row_blocks_) * kBlockFloats; }
  static constexpr ptrdiff_t col_floats() { return kBlockFloats; }
  static size_t offset(ptrdiff_t row_floats, int r, int c, int part, int lane) {
    return size_t(r) * row_floats + size_t(c) * kBlockFloats + size_t(part) * kLanes + lane;
  }

  void forward(float* work) const;
  void inverse(float* work) const;
  // Half spectra of groups A and B times scale (b.re null: B is not stored).
  void split(const float* work, LaneSpectrum a, LaneSpectrum b, float scale) const;
  // Work buffer from the half spectra of A and B (b.re null: B is zero), ready for inverse().
  void merge(float* work, ConstLaneSpectrum a, ConstLaneSpectrum b) const;
  // The blocks of the forward-transformed work buffer that bin (u, v) of the half spectra is made
  // of: Z[u, v] and Z[-u, -v].
  std::pair<const float*, const float*> split_sources(const float* work, int u, int v) const {
    const float* p = work + pos_h_[u] * row_floats() + ptrdiff_t(pos_w_[v]) * kBlockFloats;
    const float* q = work + pos_h_[(Th_ - u) & (Th_ - 1)] * row_floats() +
                     ptrdiff_t(pos_w_[(Tw_ - v) & (Tw_ - 1)]) * kBlockFloats;
    return {p, q};
  }

 private:
  int Th_, Tw_, row_blocks_;
  std::vector<float> twr_h_, twi_h_, twr_w_, twi_w_;  // exp(-2 pi i t / n), t < n / 2
  std::vector<int> pos_h_, pos_w_;                    // natural index -> bit-reversed position
};

// split() rounded to bfloat16 pairs (round to nearest even): the same values, then rounded; bin 0
// also unrounded into dc. Requires cpu_has_bf16() (bgemm.h).
void split_bf16(const LaneFft& f, const float* work, PairSpectrum a, PairSpectrum b, float scale);

}  // namespace grasp::kernels::fft::detail
