// Overlap-save FFT convolution kernels (forward, backward-input, backward-weight) on FFTW single precision.
#include <fftw3.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

#include "autograd/kernels/conv_fft_detail.h"
#include "autograd/kernels/scratch.h"
#include "common/check.h"

namespace grasp::kernels::fft {
namespace {

using detail::kBlockFloats;
using detail::kLanes;
using detail::Tiling;

// Spectral scratch per chunk of images stays under this many bytes (at least one image).
constexpr size_t kChunkBytes = size_t(64) << 20;

// 64-byte aligned pooled floats: full AVX-512 lines for the spectra, and one alignment for every
// array handed to FFTW (new-array execute needs the alignment the plans were made with).
using Buffer = ScratchBuffer;
Buffer alloc_floats(size_t n) { return ScratchBuffer(std::max<size_t>(n, kBlockFloats)); }

struct Plan {
  fftwf_plan r2c = nullptr, c2r = nullptr;
};

// FFTW plans per transform size, made once (FFTW_MEASURE) and kept for the process lifetime.
// The FFTW planner is not thread-safe, so planning holds a mutex; executing a plan on new arrays is.
Plan plan_for(int Th, int Tw) {
  static std::mutex mu;
  static std::map<std::pair<int, int>, Plan> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find({Th, Tw});
  if (it != cache.end()) return it->second;
  Buffer real = alloc_floats(size_t(Th) * Tw), spec = alloc_floats(2 * size_t(Th) * (Tw / 2 + 1));
  auto* c = reinterpret_cast<fftwf_complex*>(spec.get());
  Plan p;
  p.r2c = fftwf_plan_dft_r2c_2d(Th, Tw, real.get(), c, FFTW_MEASURE);
  p.c2r = fftwf_plan_dft_c2r_2d(Th, Tw, c, real.get(), FFTW_MEASURE);
  GRASP_CHECK(p.r2c && p.c2r, "fft conv: FFTW could not plan a ", Th, "x", Tw, " transform");
  cache.emplace(std::make_pair(Th, Tw), p);
  return p;
}

// Spectra of rows x cols real tiles in block layout [block][row][col][kBlockFloats].
struct Spectra {
  int rows = 0, cols = 0, blocks = 0;
  Buffer data;
  Spectra(int rows_, int cols_, int blocks_)
      : rows(rows_), cols(cols_), blocks(blocks_), data(alloc_floats(size_t(blocks_) * rows_ * cols_ * kBlockFloats)) {}
  float* at(int b, int r, int c) { return data.get() + ((size_t(b) * rows + r) * cols + c) * kBlockFloats; }
  const float* at(int b, int r, int c) const {
    return data.get() + ((size_t(b) * rows + r) * cols + c) * kBlockFloats;
  }
};

// Per-thread scratch: one real tile [Th, Tw] and its half spectrum [Th, Tw/2 + 1] (interleaved complex).
struct Scratch {
  Buffer real, spec;
  explicit Scratch(const Tiling& t)
      : real(alloc_floats(size_t(t.Th) * t.Tw)), spec(alloc_floats(size_t(t.blocks()) * kBlockFloats)) {}
};

// real[Th, Tw] = plane[row0 + r, col0 + c] for r < take_h, c < take_w inside the plane [H, W]; 0 elsewhere.
void load_window(const float* plane, int H, int W, int row0, int col0, int take_h, int take_w, const Tiling& t,
                 float* real) {
  const int c_lo = std::clamp(-col0, 0, take_w), c_hi = std::clamp(W - col0, c_lo, take_w);
  for (int r = 0; r < t.Th; ++r) {
    float* d = real + size_t(r) * t.Tw;
    const int ih = row0 + r;
    if (r >= take_h || ih < 0 || ih >= H) {
      std::memset(d, 0, sizeof(float) * t.Tw);
      continue;
    }
    const float* s = plane + size_t(ih) * W + col0;
    std::memset(d, 0, sizeof(float) * c_lo);
    std::memcpy(d + c_lo, s + c_lo, sizeof(float) * (c_hi - c_lo));
    std::memset(d + c_hi, 0, sizeof(float) * (t.Tw - c_hi));
  }
}

// r2c of s.real, scaled and scattered into entry (r, c) of every block of out.
void to_spectrum(const Plan& p, const Tiling& t, Scratch& s, Spectra& out, int r, int c, float scale) {
  fftwf_execute_dft_r2c(p.r2c, s.real.get(), reinterpret_cast<fftwf_complex*>(s.spec.get()));
  const int bins = t.bins();
  const float* src = s.spec.get();
  for (int b = 0; b < out.blocks; ++b) {
    float* dst = out.at(b, r, c);
    const int lo = b * kLanes, n = std::min(kLanes, bins - lo);
    for (int l = 0; l < n; ++l) {
      dst[l] = src[2 * (lo + l)] * scale;
      dst[kLanes + l] = src[2 * (lo + l) + 1] * scale;
    }
    for (int l = n; l < kLanes; ++l) dst[l] = dst[kLanes + l] = 0.0f;
  }
}

// s.real = c2r of entry (r, c) of in (unnormalized, as FFTW computes it).
void from_spectrum(const Plan& p, const Tiling& t, Scratch& s, const Spectra& in, int r, int c) {
  const int bins = t.bins();
  float* dst = s.spec.get();
  for (int b = 0; b < in.blocks; ++b) {
    const float* src = in.at(b, r, c);
    const int lo = b * kLanes, n = std::min(kLanes, bins - lo);
    for (int l = 0; l < n; ++l) {
      dst[2 * (lo + l)] = src[l];
      dst[2 * (lo + l) + 1] = src[kLanes + l];
    }
  }
  fftwf_execute_dft_c2r(p.c2r, reinterpret_cast<fftwf_complex*>(dst), s.real.get());
}

// Images per chunk so that spectra of `channels` planes per image stay within kChunkBytes.
int images_per_chunk(const ConvGeom& g, const Tiling& t, int channels) {
  const size_t per_image = size_t(channels) * t.tiles() * t.blocks() * kBlockFloats * sizeof(float);
  return int(std::clamp<size_t>(kChunkBytes / std::max<size_t>(per_image, 1), 1, size_t(g.N)));
}

// Weight spectra W[block][co][ci] of the zero-padded kernels, scaled by 1 / (Th * Tw).
void weight_spectra(const ConvGeom& g, const Tiling& t, const Plan& p, Scratch& s, const float* w, Spectra& W) {
  const float scale = 1.0f / (float(t.Th) * t.Tw);
  const int kk = g.kH * g.kW;
#pragma omp for schedule(static)
  for (int e = 0; e < g.C_out * g.C_in; ++e) {
    load_window(w + size_t(e) * kk, g.kH, g.kW, 0, 0, g.kH, g.kW, t, s.real.get());
    to_spectrum(p, t, s, W, e / g.C_in, e % g.C_in, scale);
  }
}

// X[block][ci][col] for images [n0, n0 + ni): the padded-input windows of every tile.
void input_spectra(const ConvGeom& g, const Tiling& t, const Plan& p, Scratch& s, const float* x, int n0, int ni,
                   Spectra& X) {
  const int P = t.tiles(), per_image = g.C_in * P;
  const size_t HW = size_t(g.H) * g.W;
#pragma omp for schedule(static)
  for (int e = 0; e < ni * per_image; ++e) {
    const int nl = e / per_image, ci = (e % per_image) / P, tile = e % P;
    const int th = tile / t.tiles_w, tw = tile % t.tiles_w;
    load_window(x + (size_t(n0 + nl) * g.C_in + ci) * HW, g.H, g.W, th * t.Vh - g.pad_h, tw * t.Vw - g.pad_w, t.Th,
                t.Tw, t, s.real.get());
    to_spectrum(p, t, s, X, ci, nl * P + tile, 1.0f);
  }
}

// G[block][co][col] for images [n0, n0 + ni): each tile's V x V block of gy, zero-padded to T x T.
void output_grad_spectra(const ConvGeom& g, const Tiling& t, const Plan& p, Scratch& s, const float* gy, int n0,
                         int ni, Spectra& G) {
  const int P = t.tiles(), per_image = g.C_out * P, Ho = g.H_out(), Wo = g.W_out();
  const size_t HWo = size_t(Ho) * Wo;
#pragma omp for schedule(static)
  for (int e = 0; e < ni * per_image; ++e) {
    const int nl = e / per_image, co = (e % per_image) / P, tile = e % P;
    const int th = tile / t.tiles_w, tw = tile % t.tiles_w;
    load_window(gy + (size_t(n0 + nl) * g.C_out + co) * HWo, Ho, Wo, th * t.Vh, tw * t.Vw, t.Vh, t.Vw, t,
                s.real.get());
    to_spectrum(p, t, s, G, co, nl * P + tile, 1.0f);
  }
}

struct Setup {
  Tiling t;
  Plan p;
  int imgs = 1;
};

Setup setup(const ConvGeom& g, const Options& opt) {
  Setup s;
  s.t = detail::pick_tiling(g, opt);
  s.p = plan_for(s.t.Th, s.t.Tw);
  s.imgs = opt.chunk_images > 0 ? std::min(opt.chunk_images, g.N) : images_per_chunk(g, s.t, g.C_in + g.C_out);
  return s;
}

}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const Options& opt) {
  const Setup su = setup(g, opt);
  const Tiling& t = su.t;
  const int P = t.tiles(), nb = t.blocks(), Ho = g.H_out(), Wo = g.W_out();
  const size_t HWo = size_t(Ho) * Wo;
  Spectra W(g.C_out, g.C_in, nb), X(g.C_in, su.imgs * P, nb), Y(g.C_out, su.imgs * P, nb);
#pragma omp parallel
  {
    Scratch s(t);
    weight_spectra(g, t, su.p, s, w, W);
    for (int n0 = 0; n0 < g.N; n0 += su.imgs) {
      const int ni = std::min(su.imgs, g.N - n0);
      input_spectra(g, t, su.p, s, x, n0, ni, X);
#pragma omp for schedule(static)
      for (int b = 0; b < nb; ++b)  // Y[co][col] = sum_ci conj(W[co][ci]) X[ci][col]
        detail::complex_block_gemm(g.C_out, ni * P, g.C_in, true, W.at(b, 0, 0), g.C_in, 1, X.at(b, 0, 0), 1, X.cols,
                                   Y.at(b, 0, 0), Y.cols, 1, false);
      const int per_image = g.C_out * P;
#pragma omp for schedule(static)
      for (int e = 0; e < ni * per_image; ++e) {
        const int nl = e / per_image, co = (e % per_image) / P, tile = e % P;
        const int th = tile / t.tiles_w, tw = tile % t.tiles_w;
        from_spectrum(su.p, t, s, Y, co, nl * P + tile);
        const float b = bias ? bias[co] : 0.0f;
        const int r0 = th * t.Vh, c0 = tw * t.Vw, nr = std::min(t.Vh, Ho - r0), nc = std::min(t.Vw, Wo - c0);
        float* plane = y + (size_t(n0 + nl) * g.C_out + co) * HWo;
        for (int r = 0; r < nr; ++r) {
          const float* src = s.real.get() + size_t(r) * t.Tw;
          float* dst = plane + size_t(r0 + r) * Wo + c0;
          for (int c = 0; c < nc; ++c) dst[c] = src[c] + b;
        }
      }
    }
  }
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx, const Options& opt) {
  const Setup su = setup(g, opt);
  const Tiling& t = su.t;
  const int P = t.tiles(), nb = t.blocks();
  const size_t HW = size_t(g.H) * g.W;
  Spectra W(g.C_out, g.C_in, nb), G(g.C_out, su.imgs * P, nb), GX(g.C_in, su.imgs * P, nb);
#pragma omp parallel
  {
    Scratch s(t);
    weight_spectra(g, t, su.p, s, w, W);
    for (int n0 = 0; n0 < g.N; n0 += su.imgs) {
      const int ni = std::min(su.imgs, g.N - n0);
      output_grad_spectra(g, t, su.p, s, gy, n0, ni, G);
#pragma omp for schedule(static)
      for (int b = 0; b < nb; ++b)  // GX[ci][col] = sum_co W[co][ci] G[co][col]
        detail::complex_block_gemm(g.C_in, ni * P, g.C_out, false, W.at(b, 0, 0), 1, g.C_in, G.at(b, 0, 0), 1, G.cols,
                                   GX.at(b, 0, 0), GX.cols, 1, false);
      // Each (image, channel) plane is owned by one thread: its tiles overlap-add without races.
#pragma omp for schedule(static)
      for (int e = 0; e < ni * g.C_in; ++e) {
        const int nl = e / g.C_in, ci = e % g.C_in;
        float* plane = gx + (size_t(n0 + nl) * g.C_in + ci) * HW;
        std::memset(plane, 0, sizeof(float) * HW);
        for (int tile = 0; tile < P; ++tile) {
          const int th = tile / t.tiles_w, tw = tile % t.tiles_w;
          from_spectrum(su.p, t, s, GX, ci, nl * P + tile);
          const int r0 = th * t.Vh - g.pad_h, c0 = tw * t.Vw - g.pad_w;
          const int r_lo = std::max(0, -r0), r_hi = std::min(t.Th, g.H - r0);
          const int c_lo = std::max(0, -c0), c_hi = std::min(t.Tw, g.W - c0);
          for (int r = r_lo; r < r_hi; ++r) {
            const float* src = s.real.get() + size_t(r) * t.Tw;
            float* dst = plane + size_t(r0 + r) * g.W + c0;
            for (int c = c_lo; c < c_hi; ++c) dst[c] += src[c];
          }
        }
      }
    }
  }
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const Options& opt) {
  const Setup su = setup(g, opt);
  const Tiling& t = su.t;
  const int P = t.tiles(), nb = t.blocks();
  const size_t HWo = size_t(g.H_out()) * g.W_out();
  const float scale = 1.0f / (float(t.Th) * t.Tw);
  Spectra X(g.C_in, su.imgs * P, nb), G(g.C_out, su.imgs * P, nb), GW(g.C_out, g.C_in, nb);
#pragma omp parallel
  {
    Scratch s(t);
    for (int n0 = 0; n0 < g.N; n0 += su.imgs) {
      const int ni = std::min(su.imgs, g.N - n0);
      input_spectra(g, t, su.p, s, x, n0, ni, X);
      output_grad_spectra(g, t, su.p, s, gy, n0, ni, G);
#pragma omp for schedule(static)
      for (int b = 0; b < nb; ++b)  // GW[co][ci] += sum_col conj(G[co][col]) X[ci][col]
        detail::complex_block_gemm(g.C_out, g.C_in, ni * P, true, G.at(b, 0, 0), G.cols, 1, X.at(b, 0, 0), X.cols, 1,
                                   GW.at(b, 0, 0), g.C_in, 1, n0 > 0);
    }
    const int kk = g.kH * g.kW;
#pragma omp for schedule(static)
    for (int e = 0; e < g.C_out * g.C_in; ++e) {
      from_spectrum(su.p, t, s, GW, e / g.C_in, e % g.C_in);
      for (int kh = 0; kh < g.kH; ++kh)
        for (int kw = 0; kw < g.kW; ++kw) gw[size_t(e) * kk + kh * g.kW + kw] = s.real[size_t(kh) * t.Tw + kw] * scale;
    }
    if (gbias) {
#pragma omp for schedule(static)
      for (int co = 0; co < g.C_out; ++co) {
        double sum = 0.0;
        for (int n = 0; n < g.N; ++n) {
          const float* plane = gy + (size_t(n) * g.C_out + co) * HWo;
          for (size_t i = 0; i < HWo; ++i) sum += plane[i];
        }
        gbias[co] = float(sum);
      }
    }
  }
}

}  // namespace grasp::kernels::fft
