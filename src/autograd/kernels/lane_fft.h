// 2-D FFTs of 32 real tiles at once: one tile per SIMD lane, two lane groups packed as one complex tile.
#pragma once
#include <cstddef>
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

 private:
  int Th_, Tw_, row_blocks_;
  std::vector<float> twr_h_, twi_h_, twr_w_, twi_w_;  // exp(-2 pi i t / n), t < n / 2
  std::vector<int> pos_h_, pos_w_;                    // natural index -> bit-reversed position
};

}  // namespace grasp::kernels::fft::detail
