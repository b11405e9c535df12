// Reference convolution loops (direct sums, double accumulation): the test oracle for conv.h.
#include "autograd/kernels/conv.h"

#include <cstddef>

namespace grasp::kernels::reference {
namespace {

// Offsets into the NCHW arrays of one geometry.
struct Index {
  const ConvGeom& g;
  int Ho, Wo;
  explicit Index(const ConvGeom& geom) : g(geom), Ho(geom.H_out()), Wo(geom.W_out()) {}
  size_t x(int n, int c, int h, int w) const {
    return ((size_t(n) * g.C_in + c) * g.H + h) * g.W + w;
  }
  size_t y(int n, int c, int h, int w) const { return ((size_t(n) * g.C_out + c) * Ho + h) * Wo + w; }
  size_t wt(int co, int ci, int kh, int kw) const {
    return ((size_t(co) * g.C_in + ci) * g.kH + kh) * g.kW + kw;
  }
};

}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y) {
  const Index ix(g);
  for (int n = 0; n < g.N; ++n)
    for (int co = 0; co < g.C_out; ++co)
      for (int oh = 0; oh < ix.Ho; ++oh)
        for (int ow = 0; ow < ix.Wo; ++ow) {
          double s = bias ? bias[co] : 0.0;
          for (int ci = 0; ci < g.C_in; ++ci)
            for (int kh = 0; kh < g.kH; ++kh) {
              const int ih = oh * g.stride_h - g.pad_h + kh;
              if (ih < 0 || ih >= g.H) continue;
              for (int kw = 0; kw < g.kW; ++kw) {
                const int iw = ow * g.stride_w - g.pad_w + kw;
                if (iw < 0 || iw >= g.W) continue;
                s += double(x[ix.x(n, ci, ih, iw)]) * w[ix.wt(co, ci, kh, kw)];
              }
            }
          y[ix.y(n, co, oh, ow)] = float(s);
        }
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx) {
  const Index ix(g);
  for (int n = 0; n < g.N; ++n)
    for (int ci = 0; ci < g.C_in; ++ci)
      for (int ih = 0; ih < g.H; ++ih)
        for (int iw = 0; iw < g.W; ++iw) {
          double s = 0.0;
          for (int co = 0; co < g.C_out; ++co)
            for (int kh = 0; kh < g.kH; ++kh) {
              const int th = ih + g.pad_h - kh;  // = oh * stride_h
              if (th < 0 || th % g.stride_h != 0 || th / g.stride_h >= ix.Ho) continue;
              for (int kw = 0; kw < g.kW; ++kw) {
                const int tw = iw + g.pad_w - kw;
                if (tw < 0 || tw % g.stride_w != 0 || tw / g.stride_w >= ix.Wo) continue;
                s += double(gy[ix.y(n, co, th / g.stride_h, tw / g.stride_w)]) * w[ix.wt(co, ci, kh, kw)];
              }
            }
          gx[ix.x(n, ci, ih, iw)] = float(s);
        }
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias) {
  const Index ix(g);
  for (int co = 0; co < g.C_out; ++co)
    for (int ci = 0; ci < g.C_in; ++ci)
      for (int kh = 0; kh < g.kH; ++kh)
        for (int kw = 0; kw < g.kW; ++kw) {
          double s = 0.0;
          for (int n = 0; n < g.N; ++n)
            for (int oh = 0; oh < ix.Ho; ++oh) {
              const int ih = oh * g.stride_h - g.pad_h + kh;
              if (ih < 0 || ih >= g.H) continue;
              for (int ow = 0; ow < ix.Wo; ++ow) {
                const int iw = ow * g.stride_w - g.pad_w + kw;
                if (iw < 0 || iw >= g.W) continue;
                s += double(gy[ix.y(n, co, oh, ow)]) * x[ix.x(n, ci, ih, iw)];
              }
            }
          gw[ix.wt(co, ci, kh, kw)] = float(s);
        }
  if (gbias) {
    for (int co = 0; co < g.C_out; ++co) {
      double s = 0.0;
      for (int n = 0; n < g.N; ++n)
        for (int oh = 0; oh < ix.Ho; ++oh)
          for (int ow = 0; ow < ix.Wo; ++ow) s += gy[ix.y(n, co, oh, ow)];
      gbias[co] = float(s);
    }
  }
}

}  // namespace grasp::kernels::reference
