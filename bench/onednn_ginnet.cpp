// The oneDNN anchor (issue 22): the GI-NNet training step and batch-1 inference composed from oneDNN
// primitives, to time next to `grasp bench` (scripts/bench_compare.sh). oneDNN is the library that
// PyTorch's CPU builds call for convolutions; this is what a hand-written oneDNN program of the same
// network costs on the same machine and threads.
//
// The network follows src/nn/models/ginnet.cpp and grasp_model.cpp exactly (shapes, paddings, where
// BatchNorm and ReLU sit, the residual add of each inception block, sigmoid/tanh heads). oneDNN picks
// its own memory formats (format_tag::any for convolution and deconvolution) everywhere but in the
// inception trunk, which runs in nhwc (see Layout below for why); reorders are added only where one
// primitive's output format is not what the next one asks for. ReLUs after a
// convolution and the head activations are conv post-ops (backward: eltwise *_use_dst_for_bwd);
// ReLUs after BatchNorm are BatchNorm's fuse_norm_relu; the ReLU after the residual add is a post-op
// of the binary add. Concat backward is a reorder of the gradient into a plain layout and four
// reorders out of its channel sub-views.
//
// A training step (BM_OneDnnGinnetTrainStep/N) is: forward (BatchNorm batch statistics and running
// statistics update), the smooth-L1 loss gradient of the four maps against fixed random targets,
// backward data and weights of every layer (no input gradient for conv1, as in grasp), then one Adam
// step over every parameter (plain OpenMP loop), i.e. the same work as `grasp bench`'s ginnet_train.
// Not done: dropout (oneDNN 2.6 has no dropout primitive; grasp applies p=0.3/0.3/0.5 dropout in the
// middle and p=0.1 before each head, so this anchor does slightly less work than grasp).
//
// Inference (BM_OneDnnGinnetInfer/1): eval mode, BatchNorm with running statistics (fused ReLU),
// forward_inference primitives.
//
// Also: `onednn_ginnet --parity [SHARED_DIR]` checks this graph against the PyTorch golden fixtures in
// SHARED_DIR/golden (eval forward of the authors' weights; one training step's loss, every gradient,
// the Adam update and BatchNorm running statistics); `onednn_ginnet --profile [--batch N] [--size S]`
// times every primitive of both cases and prints them per layer and pass with the implementation
// oneDNN chose. Any other argument goes to Google Benchmark (--benchmark_format=json etc.).
#include <benchmark/benchmark.h>
#include <omp.h>
#include <sys/resource.h>

#include <oneapi/dnnl/dnnl.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

namespace {

using namespace dnnl;
using tag = memory::format_tag;
using dt = memory::data_type;
using dims = memory::dims;

engine& eng() {
  static engine e(engine::kind::cpu, 0);
  return e;
}

// A memory format in oneDNN's verbose notation: outer dims by stride (upper case when blocked), then
// the inner blocks, e.g. aBcd16b (nChw16c), acdb (nhwc), abcd (nchw).
std::string fmt_str(const memory::desc& d) {
  const dnnl_memory_desc_t& md = d.data;
  if (md.format_kind != dnnl_blocked) return "non-blocked";
  const dnnl_blocking_desc_t& b = md.format_desc.blocking;
  std::vector<int> idx(md.ndims);
  for (int i = 0; i < md.ndims; ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](int x, int y) { return b.strides[x] > b.strides[y]; });
  std::string s;
  for (int i : idx) {
    bool blocked = false;
    for (int k = 0; k < b.inner_nblks; ++k) blocked = blocked || b.inner_idxs[k] == i;
    s += static_cast<char>((blocked ? 'A' : 'a') + i);
  }
  for (int k = 0; k < b.inner_nblks; ++k) s += std::to_string(b.inner_blks[k]) + static_cast<char>('a' + b.inner_idxs[k]);
  return s;
}

std::string dims_str(const dims& d) {
  std::string s;
  for (size_t i = 0; i < d.size(); ++i) {
    if (i) s += 'x';
    s += std::to_string(d[i]);
  }
  return s;
}

float* fptr(const memory& m) { return static_cast<float*>(m.get_data_handle()); }
size_t nfloats(const memory::desc& d) { return d.get_size() / sizeof(float); }

memory alloc(const memory::desc& d) {
  memory m(d, eng());
  std::memset(m.get_data_handle(), 0, d.get_size());  // also touches the pages before any timing
  return m;
}

memory::desc any_md(const dims& d) { return memory::desc(d, dt::f32, tag::any); }
memory::desc plain_md(const dims& d) {
  return memory::desc(d, dt::f32, d.size() == 4 ? tag::nchw : d.size() == 1 ? tag::x : tag::oihw);
}

// One step of a sequence: a primitive with its arguments, or a plain function (loss, Adam, ...).
struct Step {
  std::string layer, pass, impl;
  primitive prim;
  std::unordered_map<int, memory> args;
  std::function<void()> fn;
};

struct Seq {
  std::vector<Step> steps;
  void add(const std::string& layer, const std::string& pass, const primitive& p, std::unordered_map<int, memory> a,
           const std::string& impl = "") {
    steps.push_back({layer, pass, impl, p, std::move(a), {}});
  }
  void add_fn(const std::string& layer, const std::string& pass, std::function<void()> f) {
    steps.push_back({layer, pass, "c++ (OpenMP)", {}, {}, std::move(f)});
  }
  void run(stream& s) const {
    for (const Step& st : steps) {
      if (st.fn) {
        st.fn();
      } else {
        st.prim.execute(s, st.args);
      }
    }
    s.wait();
  }
};

// `m` in the format `want`: m itself, or a new buffer filled by a reorder appended to `seq`.
memory reorder_to(Seq& seq, const std::string& layer, const memory& m, const memory::desc& want) {
  if (m.get_desc() == want) return m;
  memory r = alloc(want);
  reorder::primitive_desc pd(eng(), m.get_desc(), eng(), want);
  seq.add(layer, "reorder " + fmt_str(m.get_desc()) + " -> " + fmt_str(want), reorder(pd),
          {{DNNL_ARG_FROM, m}, {DNNL_ARG_TO, r}}, pd.impl_info_str());
  return r;
}

// One-off reorder, executed now.
void reorder_now(const memory& from, const memory& to) {
  stream s(eng());
  reorder(from, to).execute(s, const_cast<memory&>(from), const_cast<memory&>(to));
  s.wait();
}

// A trainable tensor in the format its forward primitive chose; `user` is the PyTorch layout.
struct Param {
  std::string name;
  dims shape;            // logical dims (oneDNN order: OC, IC, KH, KW for conv and deconv)
  memory::desc user_md;  // PyTorch layout: oihw (conv), iohw (ConvTranspose: [in, out, kh, kw]), x
  memory w, g, m, v;     // value, gradient, Adam moments: all in w's format
};

// Running statistics of one BatchNorm (PyTorch buffers).
struct BnBuffers {
  std::string name;
  memory running_mean, running_var;
};

struct ConvRec {
  std::string name;
  bool deconv = false;
  algorithm act = algorithm::undef;  // post-op activation: eltwise_relu / eltwise_logistic / eltwise_tanh
  dims src_dims, w_dims, dst_dims, strides, pl, pr;
  tag src_tag = tag::any, dst_tag = tag::any;  // activation formats (weights: always any)
  Param *w = nullptr, *b = nullptr;
  memory src, dst;
  convolution_forward::primitive_desc cpd;
  deconvolution_forward::primitive_desc dpd;
};

struct BnRec {
  std::string name;
  bool relu = false;
  normalization_flags flags{};
  Param *scale = nullptr, *shift = nullptr;
  BnBuffers* buf = nullptr;
  memory src, dst, mean, var, ws;
  batch_normalization_forward::primitive_desc pd;
};

struct PoolRec {
  memory src, dst, ws;
  dims src_dims;
  pooling_forward::primitive_desc pd;
};

struct InceptionRec {
  std::string name;
  memory x;  // block input
  ConvRec c1, c2pre, c2, c3pre, c3, c4;
  PoolRec pool;
  memory cat, s;  // concat, relu(concat + x)
  std::vector<int> widths;
};

template <bool D>
struct Kinds;
template <>
struct Kinds<false> {
  using F = convolution_forward;
  using BD = convolution_backward_data;
  using BW = convolution_backward_weights;
  static constexpr algorithm alg = algorithm::convolution_direct;
  static F::primitive_desc& pd(ConvRec& r) { return r.cpd; }
};
template <>
struct Kinds<true> {
  using F = deconvolution_forward;
  using BD = deconvolution_backward_data;
  using BW = deconvolution_backward_weights;
  static constexpr algorithm alg = algorithm::deconvolution_direct;
  static F::primitive_desc& pd(ConvRec& r) { return r.dpd; }
};

algorithm use_dst_for_bwd(algorithm a) {
  switch (a) {
    case algorithm::eltwise_relu: return algorithm::eltwise_relu_use_dst_for_bwd;
    case algorithm::eltwise_logistic: return algorithm::eltwise_logistic_use_dst_for_bwd;
    case algorithm::eltwise_tanh: return algorithm::eltwise_tanh_use_dst_for_bwd;
    default: throw std::logic_error("no use_dst_for_bwd variant");
  }
}

// Activation formats. Convolutions pick their own (format_tag::any) everywhere except in the inception
// trunk. There, oneDNN's concat cannot write channel views of its preferred blocked format (nChw16c) at
// offsets 36/104/120 (not multiples of 16), so with "any" it falls back to a reference concat into plain
// nchw, and the 128-channel BatchNorm, add, pool and sums then run nchw kernels with reorders around
// every branch. "trunk_nhwc" (the default: 10-20% faster per training step, single-thread measurements)
// runs the five inception blocks in nhwc instead: dense channel views for concat, oneDNN's nhwc
// BatchNorm/pool/eltwise kernels and brgconv convolutions, one reorder in and one out. An all-nhwc
// network is not offered: conv1 (4 input channels) has only a reference implementation for nhwc in
// training (~50x slower), and oneDNN 2.6's nhwc BatchNorm at 32x225x225 computes the batch variance with
// 6e-4 relative error (the gradients then miss PyTorch's by 8e-3). ONEDNN_GINNET_LAYOUT=any|trunk_nhwc.
enum class Layout { any, trunk_nhwc };

Layout layout_from_env() {
  const char* e = std::getenv("ONEDNN_GINNET_LAYOUT");
  const std::string v = e ? e : "trunk_nhwc";
  if (v == "any") return Layout::any;
  if (v == "trunk_nhwc") return Layout::trunk_nhwc;
  throw std::invalid_argument("ONEDNN_GINNET_LAYOUT must be any or trunk_nhwc, got " + v);
}

const char* layout_name(Layout l) { return l == Layout::any ? "any" : "trunk_nhwc"; }

// GI-NNet (REFERENCE.md §1; src/nn/models/ginnet.cpp) as a oneDNN graph: forward, and in training
// the backward sequence and an Adam step.
class GinNetDnnl {
 public:
  GinNetDnnl(int batch, int size, bool training, Layout layout = layout_from_env(), int c_in = 4, int cs = 32)
      : N_(batch), S_(size), train_(training), layout_(layout) {
    if (size % 4 || size < 16) throw std::invalid_argument("size must be a multiple of 4, >= 16");
    input_ = alloc(plain_md({N_, c_in, S_, S_}));
    build(c_in, cs);
  }

  Seq fwd, loss, bwd, opt;
  stream strm{eng()};

  memory& input() { return input_; }
  std::vector<memory>& outputs_plain() { return out_plain_; }  // [N,1,S,S] nchw after loss/forward
  std::vector<memory>& targets() { return target_; }           // [N,1,S,S] nchw
  std::deque<Param>& params() { return params_; }
  std::deque<BnBuffers>& bn_buffers() { return bufs_; }
  float last_loss() const { return loss_value_; }
  int adam_steps() const { return adam_t_; }

  void forward() { fwd.run(strm); }
  void train_step() {
    fwd.run(strm);
    loss.run(strm);
    bwd.run(strm);
    opt.run(strm);
  }
  // Eval forward; the outputs are reordered into outputs_plain().
  void infer() {
    fwd.run(strm);
    out_reorders_.run(strm);
  }

  // Kaiming-normal conv/deconv weights (fan_in), zero biases, BatchNorm 1/0, running stats 0/1.
  void init_random(uint64_t seed) {
    std::mt19937_64 gen(seed);
    for (Param& p : params_) {
      std::vector<float> u(p.user_md.get_size() / sizeof(float), 0.f);
      const bool is_bn_scale = p.name.find("bn") == 0 && p.name.find(".weight") != std::string::npos;
      if (p.shape.size() == 4) {
        const double fan_in = static_cast<double>(p.shape[1]) * p.shape[2] * p.shape[3];
        std::normal_distribution<float> nd(0.f, static_cast<float>(std::sqrt(2.0 / fan_in)));
        for (float& x : u) x = nd(gen);
      } else if (is_bn_scale) {
        std::fill(u.begin(), u.end(), 1.f);
      }
      set_param(p, u.data());
    }
    for (BnBuffers& b : bufs_) {
      std::fill_n(fptr(b.running_mean), nfloats(b.running_mean.get_desc()), 0.f);
      std::fill_n(fptr(b.running_var), nfloats(b.running_var.get_desc()), 1.f);
    }
  }

  void set_param(Param& p, const float* user) {
    memory u(p.user_md, eng(), const_cast<float*>(user));
    reorder_now(u, p.w);
  }
  std::vector<float> get(const memory& m, const memory::desc& user_md) const {
    std::vector<float> out(user_md.get_size() / sizeof(float));
    memory u(user_md, eng(), out.data());
    reorder_now(m, u);
    return out;
  }
  Param* find_param(const std::string& name) {
    for (Param& p : params_)
      if (p.name == name) return &p;
    return nullptr;
  }

  // Debug: each training BatchNorm's batch mean/variance against a float64 recomputation from its input.
  void check_bn_stats() {
    std::vector<BnRec*> all;
    for (auto& b : bns_) all.push_back(&b);
    for (auto& b : bnis_) all.push_back(&b);
    for (BnRec* r : all) {
      const dims d = r->src.get_desc().dims();
      const auto x = get(r->src, plain_md(d));
      const int64_t C = d[1], hw = d[2] * d[3];
      double em = 0, ev = 0;
      for (int64_t c = 0; c < C; ++c) {
        double m = 0, v = 0;
        for (int64_t n = 0; n < d[0]; ++n)
          for (int64_t j = 0; j < hw; ++j) m += x[(n * C + c) * hw + j];
        m /= double(d[0] * hw);
        for (int64_t n = 0; n < d[0]; ++n)
          for (int64_t j = 0; j < hw; ++j) v += (x[(n * C + c) * hw + j] - m) * (x[(n * C + c) * hw + j] - m);
        v /= double(d[0] * hw);
        em = std::max(em, std::fabs(fptr(r->mean)[c] - m) / (std::sqrt(v) + 1e-12));
        ev = std::max(ev, std::fabs(fptr(r->var)[c] - v) / v);
      }
      std::printf("  %s: mean error / std %.3g, variance relative error %.3g\n", r->name.c_str(), em, ev);
    }
  }

  // Steps with their layer, pass and implementation, for --profile.
  std::vector<const Seq*> sequences() const { return {&fwd, &loss, &bwd, &opt}; }

  std::vector<std::string> shape_lines;  // one line per layer: geometry and chosen formats

 private:
  int N_, S_;
  bool train_;
  Layout layout_;
  memory input_;
  std::deque<Param> params_;
  std::deque<BnBuffers> bufs_;
  std::vector<ConvRec> stem_, dec_, heads_;
  std::vector<BnRec> bns_;
  std::vector<InceptionRec> incs_;
  std::vector<BnRec> bnis_;
  std::vector<memory> out_plain_, target_, dout_plain_;
  Seq out_reorders_;
  float loss_value_ = 0;
  int adam_t_ = 0;

  prop_kind pk() const { return train_ ? prop_kind::forward_training : prop_kind::forward_inference; }

  Param* make_param(const std::string& name, const dims& shape, tag user, const memory::desc& md) {
    Param p;
    p.name = name;
    p.shape = shape;
    p.user_md = memory::desc(shape, dt::f32, user);
    p.w = alloc(md);
    if (train_) p.g = alloc(md), p.m = alloc(md), p.v = alloc(md);
    params_.push_back(std::move(p));
    return &params_.back();
  }

  // ---- convolution / deconvolution ----
  ConvRec conv_rec(const std::string& name, bool deconv, const dims& src_dims, int oc, int k, int s, int pl, int pr,
                   algorithm act) {
    ConvRec r;
    r.name = name;
    r.deconv = deconv;
    r.act = act;
    r.src_dims = src_dims;
    const bool trunk = name.rfind("inception", 0) == 0;
    const tag t = layout_ == Layout::trunk_nhwc && trunk ? tag::nhwc : tag::any;
    r.src_tag = t;
    r.dst_tag = t;
    const int64_t h = src_dims[2];
    const int64_t ho = deconv ? (h - 1) * s - pl - pr + k : (h + pl + pr - k) / s + 1;
    r.dst_dims = {src_dims[0], oc, ho, ho};
    r.w_dims = {oc, src_dims[1], k, k};
    r.strides = {s, s};
    r.pl = {pl, pl};
    r.pr = {pr, pr};
    return r;
  }

  template <bool D>
  memory conv_fwd(ConvRec& r, const memory& x) {
    using K = Kinds<D>;
    const memory::desc bias_md({r.dst_dims[1]}, dt::f32, tag::x);
    typename K::F::desc d(pk(), K::alg, memory::desc(r.src_dims, dt::f32, r.src_tag), any_md(r.w_dims), bias_md,
                          memory::desc(r.dst_dims, dt::f32, r.dst_tag), r.strides, r.pl, r.pr);
    primitive_attr attr;
    if (r.act != algorithm::undef) {
      post_ops po;
      po.append_eltwise(1.f, r.act, 0.f, 0.f);
      attr.set_post_ops(po);
    }
    auto& pd = K::pd(r);
    pd = typename K::F::primitive_desc(d, attr, eng());
    r.src = reorder_to(fwd, r.name, x, pd.src_desc());
    r.w = make_param(r.name + ".weight", r.w_dims, D ? tag::iohw : tag::oihw, pd.weights_desc());
    r.b = make_param(r.name + ".bias", {r.dst_dims[1]}, tag::x, bias_md);
    r.dst = alloc(pd.dst_desc());
    fwd.add(r.name, "forward", typename K::F(pd),
            {{DNNL_ARG_SRC, r.src}, {DNNL_ARG_WEIGHTS, r.w->w}, {DNNL_ARG_BIAS, r.b->w}, {DNNL_ARG_DST, r.dst}},
            pd.impl_info_str());
    shape_lines.push_back(r.name + (D ? " (deconv)" : "") + ": " + dims_str(r.src_dims) + " -> " + dims_str(r.dst_dims) +
                          ", k" + std::to_string(r.w_dims[2]) + " s" + std::to_string(r.strides[0]) + " pad " +
                          std::to_string(r.pl[0]) + "/" + std::to_string(r.pr[0]) + "; src " + fmt_str(pd.src_desc()) +
                          ", weights " + fmt_str(pd.weights_desc()) + ", dst " + fmt_str(pd.dst_desc()) + "; " +
                          pd.impl_info_str());
    return r.dst;
  }
  memory conv_fwd(ConvRec& r, const memory& x) { return r.deconv ? conv_fwd<true>(r, x) : conv_fwd<false>(r, x); }

  // Backward of one conv (its post-op activation first); returns the input gradient (if need_dx).
  template <bool D>
  memory conv_bwd(ConvRec& r, const memory& dy, bool need_dx) {
    using K = Kinds<D>;
    auto& fpd = K::pd(r);
    memory g = dy;
    if (r.act != algorithm::undef) {
      g = reorder_to(bwd, r.name, dy, r.dst.get_desc());
      const algorithm a = use_dst_for_bwd(r.act);
      eltwise_forward::primitive_desc hint(eltwise_forward::desc(prop_kind::forward_training, a, r.dst.get_desc(), 0.f),
                                           eng());
      eltwise_backward::primitive_desc epd(eltwise_backward::desc(a, r.dst.get_desc(), r.dst.get_desc(), 0.f), eng(),
                                           hint);
      memory dz = alloc(epd.diff_src_desc());
      bwd.add(r.name, "activation backward", eltwise_backward(epd),
              {{DNNL_ARG_DST, r.dst}, {DNNL_ARG_DIFF_DST, g}, {DNNL_ARG_DIFF_SRC, dz}}, epd.impl_info_str());
      g = dz;
    }
    const memory::desc bias_md({r.dst_dims[1]}, dt::f32, tag::x);
    typename K::BW::primitive_desc wpd(
        typename K::BW::desc(K::alg, memory::desc(r.src_dims, dt::f32, r.src_tag), any_md(r.w_dims), bias_md,
                             memory::desc(r.dst_dims, dt::f32, r.dst_tag), r.strides, r.pl, r.pr),
        eng(), fpd);
    const memory src = reorder_to(bwd, r.name, r.src, wpd.src_desc());
    const memory gw = reorder_to(bwd, r.name, g, wpd.diff_dst_desc());
    const bool same_fmt = wpd.diff_weights_desc() == r.w->w.get_desc();
    memory dw = same_fmt ? r.w->g : alloc(wpd.diff_weights_desc());
    bwd.add(r.name, "weight grad", typename K::BW(wpd),
            {{DNNL_ARG_SRC, src}, {DNNL_ARG_DIFF_DST, gw}, {DNNL_ARG_DIFF_WEIGHTS, dw}, {DNNL_ARG_DIFF_BIAS, r.b->g}},
            wpd.impl_info_str());
    if (!same_fmt) {
      reorder::primitive_desc rpd(eng(), dw.get_desc(), eng(), r.w->g.get_desc());
      bwd.add(r.name, "reorder weight grad", reorder(rpd), {{DNNL_ARG_FROM, dw}, {DNNL_ARG_TO, r.w->g}},
              rpd.impl_info_str());
    }
    if (!need_dx) return {};
    typename K::BD::primitive_desc dpd(
        typename K::BD::desc(K::alg, memory::desc(r.src_dims, dt::f32, r.src_tag), any_md(r.w_dims),
                             memory::desc(r.dst_dims, dt::f32, r.dst_tag), r.strides, r.pl, r.pr),
        eng(), fpd);
    const memory w = reorder_to(bwd, r.name, r.w->w, dpd.weights_desc());
    const memory gd = reorder_to(bwd, r.name, g, dpd.diff_dst_desc());
    memory dx = alloc(dpd.diff_src_desc());
    bwd.add(r.name, "input grad", typename K::BD(dpd), {{DNNL_ARG_DIFF_DST, gd}, {DNNL_ARG_WEIGHTS, w}, {DNNL_ARG_DIFF_SRC, dx}},
            dpd.impl_info_str());
    return dx;
  }
  memory conv_bwd(ConvRec& r, const memory& dy, bool need_dx) {
    return r.deconv ? conv_bwd<true>(r, dy, need_dx) : conv_bwd<false>(r, dy, need_dx);
  }

  static BnRec bn_rec(const std::string& name, bool relu) {
    BnRec r;
    r.name = name;
    r.relu = relu;
    return r;
  }

  // ---- BatchNorm (PyTorch: eps 1e-5, momentum 0.1, unbiased running variance) ----
  memory bn_fwd(BnRec& r, const memory& x) {
    const dims xd = x.get_desc().dims();
    const int64_t C = xd[1];
    normalization_flags f = normalization_flags::use_scale | normalization_flags::use_shift;
    if (r.relu) f = f | normalization_flags::fuse_norm_relu;
    r.flags = f;
    if (!train_) f = f | normalization_flags::use_global_stats;
    r.pd = batch_normalization_forward::primitive_desc(batch_normalization_forward::desc(pk(), x.get_desc(), 1e-5f, f),
                                                       eng());
    const memory::desc cmd({C}, dt::f32, tag::x);
    r.scale = make_param(r.name + ".weight", {C}, tag::x, cmd);
    r.shift = make_param(r.name + ".bias", {C}, tag::x, cmd);
    bufs_.push_back({r.name, alloc(cmd), alloc(cmd)});
    r.buf = &bufs_.back();
    r.src = x;
    r.dst = alloc(r.pd.dst_desc());
    std::unordered_map<int, memory> args = {
        {DNNL_ARG_SRC, x}, {DNNL_ARG_DST, r.dst}, {DNNL_ARG_SCALE, r.scale->w}, {DNNL_ARG_SHIFT, r.shift->w}};
    if (train_) {
      r.mean = alloc(r.pd.mean_desc());
      r.var = alloc(r.pd.variance_desc());
      if (r.relu) r.ws = alloc(r.pd.workspace_desc()), args[DNNL_ARG_WORKSPACE] = r.ws;
      args[DNNL_ARG_MEAN] = r.mean;
      args[DNNL_ARG_VARIANCE] = r.var;
    } else {
      args[DNNL_ARG_MEAN] = r.buf->running_mean;
      args[DNNL_ARG_VARIANCE] = r.buf->running_var;
    }
    fwd.add(r.name, "forward", batch_normalization_forward(r.pd), args, r.pd.impl_info_str());
    if (train_) {
      const double n = static_cast<double>(xd[0]) * xd[2] * xd[3];
      const float unbias = static_cast<float>(n / std::max(1.0, n - 1));
      float *rm = fptr(r.buf->running_mean), *rv = fptr(r.buf->running_var), *m = fptr(r.mean), *v = fptr(r.var);
      fwd.add_fn(r.name, "running stats", [=] {
        for (int64_t c = 0; c < C; ++c) {
          rm[c] = 0.9f * rm[c] + 0.1f * m[c];
          rv[c] = 0.9f * rv[c] + 0.1f * v[c] * unbias;
        }
      });
    }
    shape_lines.push_back(r.name + ": " + dims_str(xd) + (r.relu ? " (+ReLU)" : "") + "; data " + fmt_str(x.get_desc()) +
                          "; " + r.pd.impl_info_str());
    return r.dst;
  }

  memory bn_bwd(BnRec& r, const memory& dy) {
    batch_normalization_backward::primitive_desc bpd(
        batch_normalization_backward::desc(prop_kind::backward, r.src.get_desc(), r.src.get_desc(), 1e-5f, r.flags), eng(),
        r.pd);
    const memory g = reorder_to(bwd, r.name, dy, bpd.diff_dst_desc());
    memory dx = alloc(bpd.diff_src_desc());
    std::unordered_map<int, memory> args = {{DNNL_ARG_SRC, r.src},          {DNNL_ARG_MEAN, r.mean},
                                            {DNNL_ARG_VARIANCE, r.var},     {DNNL_ARG_DIFF_DST, g},
                                            {DNNL_ARG_SCALE, r.scale->w},   {DNNL_ARG_SHIFT, r.shift->w},
                                            {DNNL_ARG_DIFF_SRC, dx},        {DNNL_ARG_DIFF_SCALE, r.scale->g},
                                            {DNNL_ARG_DIFF_SHIFT, r.shift->g}};
    if (r.relu) args[DNNL_ARG_WORKSPACE] = r.ws;
    bwd.add(r.name, "backward", batch_normalization_backward(bpd), args, bpd.impl_info_str());
    return dx;
  }

  // ---- inception block: four branches, concat, + x, ReLU (src/nn/models/ginnet.cpp) ----
  memory inception_fwd(InceptionRec& r, const memory& x) {
    const dims xd = x.get_desc().dims();
    const int c = static_cast<int>(xd[1]);
    const int n1 = 36 * c / 128, n5 = 16 * c / 128, np = 8 * c / 128, r3 = 32 * c / 128, r5 = 8 * c / 128;
    const int n3 = c - n1 - n5 - np;
    const algorithm relu = algorithm::eltwise_relu;
    r.x = x;
    r.c1 = conv_rec(r.name + ".conv_cat1", false, xd, n1, 1, 1, 0, 0, relu);
    r.c2pre = conv_rec(r.name + ".conv_cat2pre", false, xd, r3, 1, 1, 0, 0, relu);
    r.c3pre = conv_rec(r.name + ".conv_cat3pre", false, xd, r5, 1, 1, 0, 0, relu);
    const memory a1 = conv_fwd(r.c1, x);
    const memory a2p = conv_fwd(r.c2pre, x);
    r.c2 = conv_rec(r.name + ".conv_cat2", false, a2p.get_desc().dims(), n3, 3, 1, 1, 1, relu);
    const memory a2 = conv_fwd(r.c2, a2p);
    const memory a3p = conv_fwd(r.c3pre, x);
    r.c3 = conv_rec(r.name + ".conv_cat3", false, a3p.get_desc().dims(), n5, 5, 1, 2, 2, relu);
    const memory a3 = conv_fwd(r.c3, a3p);
    // 3x3 max pool, stride 1, pad 1 (padding excluded from the max, as PyTorch's -inf padding)
    r.pool.src_dims = xd;
    r.pool.pd = pooling_forward::primitive_desc(
        pooling_forward::desc(pk(), algorithm::pooling_max, x.get_desc(), any_md(xd), {1, 1}, {3, 3}, {1, 1}, {1, 1}), eng());
    r.pool.src = x;
    r.pool.dst = alloc(r.pool.pd.dst_desc());
    std::unordered_map<int, memory> pargs = {{DNNL_ARG_SRC, x}, {DNNL_ARG_DST, r.pool.dst}};
    if (train_) r.pool.ws = alloc(r.pool.pd.workspace_desc()), pargs[DNNL_ARG_WORKSPACE] = r.pool.ws;
    fwd.add(r.name + ".pool", "forward", pooling_forward(r.pool.pd), pargs, r.pool.pd.impl_info_str());
    r.c4 = conv_rec(r.name + ".conv_cat4", false, xd, np, 1, 1, 0, 0, relu);
    const memory a4 = conv_fwd(r.c4, r.pool.dst);
    r.widths = {n1, n3, n5, np};
    // concat along channels, into the format oneDNN picks
    concat::primitive_desc cpd(1, {a1.get_desc(), a2.get_desc(), a3.get_desc(), a4.get_desc()}, eng());
    r.cat = alloc(cpd.dst_desc());
    fwd.add(r.name + ".concat", "forward", concat(cpd),
            {{DNNL_ARG_MULTIPLE_SRC + 0, a1}, {DNNL_ARG_MULTIPLE_SRC + 1, a2}, {DNNL_ARG_MULTIPLE_SRC + 2, a3},
             {DNNL_ARG_MULTIPLE_SRC + 3, a4}, {DNNL_ARG_DST, r.cat}},
            cpd.impl_info_str());
    // s = relu(cat + x): binary add with a ReLU post-op
    const memory xr = reorder_to(fwd, r.name + ".add", x, r.cat.get_desc());
    post_ops po;
    po.append_eltwise(1.f, algorithm::eltwise_relu, 0.f, 0.f);
    primitive_attr attr;
    attr.set_post_ops(po);
    binary::primitive_desc bpd(binary::desc(algorithm::binary_add, r.cat.get_desc(), xr.get_desc(), r.cat.get_desc()),
                               attr, eng());
    r.s = alloc(bpd.dst_desc());
    fwd.add(r.name + ".add", "forward", binary(bpd), {{DNNL_ARG_SRC_0, r.cat}, {DNNL_ARG_SRC_1, xr}, {DNNL_ARG_DST, r.s}},
            bpd.impl_info_str());
    shape_lines.push_back(r.name + ": concat " + fmt_str(cpd.dst_desc()) + " (" + cpd.impl_info_str() + "), add " +
                          bpd.impl_info_str() + ", pool " + fmt_str(r.pool.pd.dst_desc()) + " " +
                          r.pool.pd.impl_info_str());
    return r.s;
  }

  memory inception_bwd(InceptionRec& r, const memory& ds_in) {
    const std::string add = r.name + ".add";
    // relu(sum) backward, from its output s
    const memory ds = reorder_to(bwd, add, ds_in, r.s.get_desc());
    eltwise_forward::primitive_desc hint(
        eltwise_forward::desc(prop_kind::forward_training, algorithm::eltwise_relu_use_dst_for_bwd, r.s.get_desc(), 0.f),
        eng());
    eltwise_backward::primitive_desc epd(
        eltwise_backward::desc(algorithm::eltwise_relu_use_dst_for_bwd, r.s.get_desc(), r.s.get_desc(), 0.f), eng(), hint);
    const memory dsum = alloc(epd.diff_src_desc());
    bwd.add(add, "relu backward", eltwise_backward(epd), {{DNNL_ARG_DST, r.s}, {DNNL_ARG_DIFF_DST, ds}, {DNNL_ARG_DIFF_SRC, dsum}},
            epd.impl_info_str());
    // concat backward: the gradient in a plain layout, each branch a channel view of it
    const dims d = r.cat.get_desc().dims();
    const memory plain = reorder_to(bwd, r.name + ".concat", dsum, memory::desc(d, dt::f32, tag::nhwc));
    std::vector<memory> parts;
    int64_t off = 0;
    ConvRec* last[4] = {&r.c1, &r.c2, &r.c3, &r.c4};
    for (int i = 0; i < 4; ++i) {
      const memory::desc sub = plain.get_desc().submemory_desc({d[0], r.widths[i], d[2], d[3]}, {0, off, 0, 0});
      off += r.widths[i];
      memory view(sub, eng(), plain.get_data_handle());
      parts.push_back(reorder_to(bwd, r.name + ".concat", view, last[i]->dst.get_desc()));
    }
    std::vector<memory> dx = {dsum};
    dx.push_back(conv_bwd(r.c1, parts[0], true));
    dx.push_back(conv_bwd(r.c2pre, conv_bwd(r.c2, parts[1], true), true));
    dx.push_back(conv_bwd(r.c3pre, conv_bwd(r.c3, parts[2], true), true));
    const memory dp = conv_bwd(r.c4, parts[3], true);
    pooling_backward::primitive_desc ppd(
        pooling_backward::desc(algorithm::pooling_max, any_md(r.pool.src_dims), any_md(r.pool.src_dims), {1, 1}, {3, 3},
                               {1, 1}, {1, 1}),
        eng(), r.pool.pd);
    const memory gp = reorder_to(bwd, r.name + ".pool", dp, ppd.diff_dst_desc());
    memory dpool = alloc(ppd.diff_src_desc());
    bwd.add(r.name + ".pool", "backward", pooling_backward(ppd),
            {{DNNL_ARG_DIFF_DST, gp}, {DNNL_ARG_WORKSPACE, r.pool.ws}, {DNNL_ARG_DIFF_SRC, dpool}}, ppd.impl_info_str());
    dx.push_back(dpool);
    return sum_into(r.name + ".grad_sum", dx, r.x.get_desc());
  }

  // Gradient fan-in: the sum of `parts` in the format `want`.
  memory sum_into(const std::string& name, const std::vector<memory>& parts, const memory::desc& want) {
    std::vector<memory::desc> mds;
    for (const memory& p : parts) mds.push_back(p.get_desc());
    sum::primitive_desc spd(want, std::vector<float>(parts.size(), 1.f), mds, eng());
    memory out = alloc(spd.dst_desc());
    std::unordered_map<int, memory> args = {{DNNL_ARG_DST, out}};
    for (size_t i = 0; i < parts.size(); ++i) args[DNNL_ARG_MULTIPLE_SRC + static_cast<int>(i)] = parts[i];
    bwd.add(name, "sum", sum(spd), args, spd.impl_info_str());
    return out;
  }

  void build(int c_in, int cs) {
    const algorithm none = algorithm::undef;
    stem_ = {conv_rec("conv1", false, {N_, c_in, S_, S_}, cs, 9, 1, 4, 4, none)};
    memory h = conv_fwd(stem_[0], input_);
    bns_.reserve(5);
    stem_.reserve(3);
    bns_.push_back(bn_rec("bn1", true));
    h = bn_fwd(bns_.back(), h);
    stem_.push_back(conv_rec("conv2", false, h.get_desc().dims(), 2 * cs, 4, 2, 1, 1, none));
    h = conv_fwd(stem_.back(), h);
    bns_.push_back(bn_rec("bn2", true));
    h = bn_fwd(bns_.back(), h);
    stem_.push_back(conv_rec("conv3", false, h.get_desc().dims(), 4 * cs, 4, 2, 1, 1, none));
    h = conv_fwd(stem_.back(), h);
    bns_.push_back(bn_rec("bn3", true));
    h = bn_fwd(bns_.back(), h);
    // (drop1 p=0.3: skipped)
    if (layout_ == Layout::trunk_nhwc) h = reorder_to(fwd, "inception1", h, memory::desc(h.get_desc().dims(), dt::f32, tag::nhwc));
    incs_.resize(5);
    bnis_.resize(5);
    for (int i = 0; i < 5; ++i) {
      incs_[i].name = "inception" + std::to_string(i + 1);
      h = inception_fwd(incs_[i], h);
      bnis_[i].name = "bni" + std::to_string(i + 1);
      bnis_[i].relu = false;  // BN without activation after each block
      h = bn_fwd(bnis_[i], h);
      // (drop2 p=0.3 after block 3 and drop3 p=0.5 after block 5: skipped)
    }
    dec_.reserve(3);
    dec_.push_back(conv_rec("conv4", true, h.get_desc().dims(), 2 * cs, 4, 2, 1, 0, none));  // pad 1, output pad 1
    h = conv_fwd(dec_.back(), h);
    bns_.push_back(bn_rec("bn4", true));
    h = bn_fwd(bns_.back(), h);
    dec_.push_back(conv_rec("conv5", true, h.get_desc().dims(), cs, 4, 2, 2, 1, none));  // pad 2, output pad 1
    h = conv_fwd(dec_.back(), h);
    bns_.push_back(bn_rec("bn5", true));
    h = bn_fwd(bns_.back(), h);
    dec_.push_back(conv_rec("conv6", true, h.get_desc().dims(), cs, 9, 1, 4, 4, none));
    const memory h6 = conv_fwd(dec_.back(), h);  // [N, cs, S+1, S+1]
    // heads (dropout p=0.1 before each: skipped): 2x2 conv cs -> 1; sigmoid, tanh, tanh, identity
    const char* names[4] = {"pos_output", "cos_output", "sin_output", "width_output"};
    const algorithm acts[4] = {algorithm::eltwise_logistic, algorithm::eltwise_tanh, algorithm::eltwise_tanh, none};
    heads_.reserve(4);
    std::vector<memory> outs;
    for (int i = 0; i < 4; ++i) {
      heads_.push_back(conv_rec(names[i], false, h6.get_desc().dims(), 1, 2, 1, 0, 0, acts[i]));
      outs.push_back(conv_fwd(heads_.back(), h6));
    }
    const dims od = outs[0].get_desc().dims();
    if (od[2] != S_ || od[3] != S_) throw std::logic_error("GI-NNet output is not S x S");
    for (int i = 0; i < 4; ++i) {
      out_plain_.push_back(reorder_to(out_reorders_, names[i], outs[i], plain_md(od)));
      if (out_plain_.back().get_desc() == outs[i].get_desc()) out_plain_.back() = outs[i];
    }
    if (!train_) return;

    // ---- loss: sum of four smooth-L1 (mean, beta 1) against fixed targets; its gradient ----
    for (int i = 0; i < 4; ++i) {
      target_.push_back(alloc(plain_md(od)));
      dout_plain_.push_back(alloc(plain_md(od)));
    }
    for (const Step& s : out_reorders_.steps) loss.steps.push_back(s);
    const int64_t n = od[0] * od[2] * od[3];
    loss.add_fn("loss", "smooth-L1 and gradient", [this, n] {
      double total = 0;
      for (int i = 0; i < 4; ++i) {
        const float *o = fptr(out_plain_[i]), *t = fptr(target_[i]);
        float* d = fptr(dout_plain_[i]);
        const float inv = 1.f / static_cast<float>(n);
        double l = 0;
#pragma omp parallel for reduction(+ : l) schedule(static)
        for (int64_t j = 0; j < n; ++j) {
          const float x = o[j] - t[j], ax = std::fabs(x);
          l += ax < 1.f ? 0.5 * x * x : ax - 0.5;
          d[j] = std::clamp(x, -1.f, 1.f) * inv;
        }
        total += l / static_cast<double>(n);
      }
      loss_value_ = static_cast<float>(total);
    });

    // ---- backward ----
    std::vector<memory> dh6;
    for (int i = 0; i < 4; ++i) {
      const memory dout = reorder_to(loss, names[i], dout_plain_[i], heads_[i].dst.get_desc());
      dh6.push_back(conv_bwd(heads_[i], dout, true));
    }
    memory g = sum_into("heads.grad_sum", dh6, h6.get_desc());
    g = conv_bwd(dec_[2], g, true);
    g = bn_bwd(bns_[4], g);
    g = conv_bwd(dec_[1], g, true);
    g = bn_bwd(bns_[3], g);
    g = conv_bwd(dec_[0], g, true);
    for (int i = 4; i >= 0; --i) {
      g = bn_bwd(bnis_[i], g);
      g = inception_bwd(incs_[i], g);
    }
    g = bn_bwd(bns_[2], g);
    g = conv_bwd(stem_[2], g, true);
    g = bn_bwd(bns_[1], g);
    g = conv_bwd(stem_[1], g, true);
    g = bn_bwd(bns_[0], g);
    conv_bwd(stem_[0], g, false);  // the input needs no gradient

    // ---- Adam (PyTorch defaults as grasp's: lr 1e-3, betas 0.9/0.999, eps 1e-8), one loop per parameter ----
    opt.add_fn("adam", "step", [this] {
      ++adam_t_;
      const float lr = 1e-3f, b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
      const float c1 = 1.f - std::pow(b1, static_cast<float>(adam_t_)), c2 = 1.f - std::pow(b2, static_cast<float>(adam_t_));
      const float step = lr / c1, rc2 = 1.f / std::sqrt(c2);
      for (Param& p : params_) {
        float *w = fptr(p.w), *gr = fptr(p.g), *m = fptr(p.m), *v = fptr(p.v);
        const int64_t k = static_cast<int64_t>(nfloats(p.w.get_desc()));
#pragma omp parallel for schedule(static) if (k > 4096)
        for (int64_t j = 0; j < k; ++j) {
          m[j] = b1 * m[j] + (1.f - b1) * gr[j];
          v[j] = b2 * v[j] + (1.f - b2) * gr[j] * gr[j];
          w[j] -= step * m[j] / (std::sqrt(v[j]) * rc2 + eps);
        }
      }
    });
  }
};

// ---------------------------------------------------------------------------------------------
// safetensors (F32/I64 only): 8-byte little-endian header length, JSON header, raw data

struct StTensor {
  std::string dtype;
  std::vector<int64_t> shape;
  std::vector<float> data;  // F32 only
};

std::map<std::string, StTensor> read_safetensors(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), 8);
  std::string header(n, '\0');
  in.read(header.data(), static_cast<std::streamsize>(n));
  std::vector<char> blob((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const nlohmann::json j = nlohmann::json::parse(header);
  std::map<std::string, StTensor> out;
  for (const auto& [k, v] : j.items()) {
    if (k == "__metadata__") continue;
    StTensor t;
    t.dtype = v.at("dtype").get<std::string>();
    t.shape = v.at("shape").get<std::vector<int64_t>>();
    const auto off = v.at("data_offsets").get<std::vector<uint64_t>>();
    if (t.dtype == "F32") {
      t.data.resize((off[1] - off[0]) / 4);
      std::memcpy(t.data.data(), blob.data() + off[0], off[1] - off[0]);
    }
    out[k] = std::move(t);
  }
  return out;
}

double rel_err(const std::vector<float>& a, const std::vector<float>& b) {
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i) num += (a[i] - b[i]) * double(a[i] - b[i]), den += double(b[i]) * b[i];
  return std::sqrt(num) / std::max(std::sqrt(den), 1e-30);
}
double max_abs(const float* a, const float* b, size_t n) {
  double m = 0;
  for (size_t i = 0; i < n; ++i) m = std::max(m, std::fabs(double(a[i]) - b[i]));
  return m;
}

void load_weights(GinNetDnnl& net, const std::map<std::string, StTensor>& w) {
  for (Param& p : net.params()) {
    const auto it = w.find(p.name);
    if (it == w.end()) throw std::runtime_error("weights lack " + p.name);
    if (it->second.data.size() != p.user_md.get_size() / 4) throw std::runtime_error("size mismatch: " + p.name);
    net.set_param(p, it->second.data.data());
  }
  for (BnBuffers& b : net.bn_buffers()) {
    const auto& m = w.at(b.name + ".running_mean").data;
    const auto& v = w.at(b.name + ".running_var").data;
    std::copy(m.begin(), m.end(), fptr(b.running_mean));
    std::copy(v.begin(), v.end(), fptr(b.running_var));
  }
}

// Batch [pcd0100, pcd0101] of the golden inputs (or targets) as one [2, 4, 224, 224] buffer.
std::vector<float> golden_batch(const std::map<std::string, StTensor>& f, const std::string& what) {
  std::vector<float> out;
  for (const char* k : {"pcd0100", "pcd0101"}) {
    const auto& t = f.at(std::string(k) + "." + what).data;
    out.insert(out.end(), t.begin(), t.end());
  }
  return out;
}

int run_parity(const std::string& shared, const std::string& fixtures) {
  // Without the shared folder: skipped (exit 77, CTest's SKIP_RETURN_CODE), a failure under GRASP_REQUIRE_SHARED=1.
  if (!std::ifstream(shared + "/golden/ginnet_train_step.safetensors")) {
    const char* req = std::getenv("GRASP_REQUIRE_SHARED");
    const bool required = req != nullptr && std::string(req) == "1";
    std::fprintf(stderr, "onednn_ginnet --parity: %s: %s/golden/ginnet_train_step.safetensors not found (GRASP_SHARED_DIR)\n",
                 required ? "error" : "skipped", shared.c_str());
    return required ? 2 : 77;
  }
  const auto weights = read_safetensors(shared + "/weights/ginnet_authors_epoch06.safetensors");
  const auto io = read_safetensors(shared + "/golden/cornell_inputs_targets.safetensors");
  const auto fwd_gold = read_safetensors(shared + "/golden/ginnet_authors_forward.safetensors");
  const auto step_gold = read_safetensors(shared + "/golden/ginnet_train_step.safetensors");
  const std::vector<float> x = golden_batch(io, "input"), t = golden_batch(io, "target");
  const size_t plane = 224 * 224;
  bool ok = true;
  const char* heads[4] = {"pos", "cos", "sin", "width"};

  // 1. eval forward (running statistics) against PyTorch's, per image and head: max |diff| <= 1e-4
  {
    GinNetDnnl net(2, 224, false);
    load_weights(net, weights);
    std::copy(x.begin(), x.end(), fptr(net.input()));
    net.infer();
    double worst = 0;
    for (int i = 0; i < 4; ++i)
      for (int n = 0; n < 2; ++n) {
        const auto& g = fwd_gold.at(std::string(n ? "pcd0101." : "pcd0100.") + heads[i]).data;
        worst = std::max(worst, max_abs(fptr(net.outputs_plain()[i]) + n * plane, g.data(), plane));
      }
    std::printf("eval forward vs PyTorch (authors' weights, pcd0100+pcd0101): max |diff| %.3g over pos/cos/sin/width %s\n",
                worst, worst <= 1e-4 ? "OK" : "FAIL (> 1e-4)");
    ok = ok && worst <= 1e-4;
  }
  // 2. one training step: loss, every gradient (relative <= 1e-3), Adam update, running statistics
  {
    GinNetDnnl net(2, 224, true);
    load_weights(net, weights);
    std::copy(x.begin(), x.end(), fptr(net.input()));
    for (int i = 0; i < 4; ++i)
      for (int n = 0; n < 2; ++n)
        std::copy_n(t.data() + (n * 4 + i) * plane, plane, fptr(net.targets()[i]) + n * plane);
    net.fwd.run(net.strm);
    net.loss.run(net.strm);
    net.bwd.run(net.strm);
    if (std::getenv("PARITY_DEBUG")) {
      const char* lk[4] = {"loss_pos", "loss_cos", "loss_sin", "loss_width"};
      for (int i = 0; i < 4; ++i) {
        const float *o = fptr(net.outputs_plain()[i]), *tt = fptr(net.targets()[i]);
        double sd = 0, l = 0;
        const size_t n = 2 * plane;
        for (size_t j = 0; j < n; ++j) {
          const double d = double(o[j]) - tt[j];
          sd += std::clamp(d, -1.0, 1.0) / n;
          l += std::fabs(d) < 1 ? 0.5 * d * d : std::fabs(d) - 0.5;
        }
        std::printf("  head %d: loss %.9g (golden %.9g), sum of d(loss)/d(out) %.9g\n", i, l / n, step_gold.at(lk[i]).data[0], sd);
      }
      const char* bk[4] = {"pos_output.bias", "cos_output.bias", "sin_output.bias", "width_output.bias"};
      for (int i = 0; i < 4; ++i)
        std::printf("  %s grad: onednn %.9g golden %.9g\n", bk[i], net.get(net.find_param(bk[i])->g, net.find_param(bk[i])->user_md)[0],
                    step_gold.at(std::string("grad.") + bk[i]).data[0]);
    }
    if (std::getenv("PARITY_DEBUG")) net.check_bn_stats();
    const float gl = step_gold.at("loss").data[0];
    std::printf("training loss %.7f, PyTorch %.7f (rel %.2g)\n", net.last_loss(), gl, std::fabs(net.last_loss() - gl) / gl);
    ok = ok && std::fabs(net.last_loss() - gl) <= 1e-4 * gl;
    // Gradients (relative: norm of the difference over the norm), with the two exceptions that
    // tests/nn/train_step_test.cpp documents for grasp itself: the conv biases feeding a training-mode
    // BatchNorm have a mathematically zero gradient (checked negligible against the weight gradient),
    // and the golden float32 stem gradients are themselves 0.7e-3..2.05e-3 off the exact ones, so the
    // stem is also checked against the float64 recomputation (tests/fixtures).
    // Tolerances are 2x looser than grasp's (2e-3, stem 3e-3, stem vs float64 3e-4): oneDNN 2.6's
    // BatchNorm computes the batch variance with up to 6e-5 relative error (PARITY_DEBUG=1 prints it
    // against a float64 recomputation), which moves the sin/width head gradients by ~1.4e-3. A wrong
    // graph (a missing term, a transposed weight, a misplaced ReLU) is off by O(1).
    const std::vector<std::string> zero_grad = {"conv1.bias", "conv2.bias", "conv3.bias", "conv4.bias", "conv5.bias"};
    const std::vector<std::string> stem = {"conv1.weight", "bn1.weight", "bn1.bias", "conv2.weight", "bn2.weight", "bn2.bias"};
    auto in = [](const std::vector<std::string>& v, const std::string& k) { return std::find(v.begin(), v.end(), k) != v.end(); };
    std::map<std::string, StTensor> exact;
    if (!fixtures.empty()) exact = read_safetensors(fixtures + "/ginnet_train_step_f64_stem.safetensors");
    auto norm = [](const std::vector<float>& v) {
      double s = 0;
      for (float x : v) s += double(x) * x;
      return std::sqrt(s);
    };
    double worst_g = 0, worst_stem64 = 0, worst_zero = 0;
    std::string worst_name;
    for (Param& p : net.params()) {
      const auto& gold = step_gold.at("grad." + p.name).data;
      const std::vector<float> mine = net.get(p.g, p.user_md);
      if (in(zero_grad, p.name)) {
        const double nw = norm(step_gold.at("grad." + p.name.substr(0, p.name.find('.')) + ".weight").data);
        worst_zero = std::max(worst_zero, norm(mine) / nw);
        continue;
      }
      const double e = rel_err(mine, gold), tol = in(stem, p.name) ? 3e-3 : 2e-3;
      if (e / tol > worst_g) worst_g = e / tol, worst_name = p.name + " " + std::to_string(e);
      if (in(stem, p.name) && !exact.empty())
        worst_stem64 = std::max(worst_stem64, rel_err(mine, exact.at("grad64." + p.name).data));
      if (std::getenv("PARITY_VERBOSE")) std::printf("  grad %-32s rel %.3g\n", p.name.c_str(), e);
    }
    std::printf("gradients vs PyTorch (%zu tensors; tolerance 2e-3, stem 3e-3): worst error / tolerance %.3g (%s) %s\n",
                net.params().size() - zero_grad.size(), worst_g, worst_name.c_str(), worst_g <= 1 ? "OK" : "FAIL");
    ok = ok && worst_g <= 1;
    std::printf("conv biases before BatchNorm: gradient norm / weight-gradient norm %.3g %s\n", worst_zero,
                worst_zero <= 1e-4 ? "OK (zero up to rounding)" : "FAIL (> 1e-4)");
    ok = ok && worst_zero <= 1e-4;
    if (!exact.empty()) {
      std::printf("stem gradients vs float64 PyTorch: worst relative error %.3g %s\n", worst_stem64,
                  worst_stem64 <= 3e-4 ? "OK" : "FAIL (> 3e-4)");
      ok = ok && worst_stem64 <= 3e-4;
    }
    double worst_b = 0;
    for (BnBuffers& b : net.bn_buffers()) {
      worst_b = std::max(worst_b, rel_err(std::vector<float>(fptr(b.running_mean), fptr(b.running_mean) + nfloats(b.running_mean.get_desc())),
                                          step_gold.at("after_step_buffer." + b.name + ".running_mean").data));
      worst_b = std::max(worst_b, rel_err(std::vector<float>(fptr(b.running_var), fptr(b.running_var) + nfloats(b.running_var.get_desc())),
                                          step_gold.at("after_step_buffer." + b.name + ".running_var").data));
    }
    std::printf("BatchNorm running statistics vs PyTorch: worst relative error %.3g %s\n", worst_b,
                worst_b <= 1e-4 ? "OK" : "FAIL (> 1e-4)");
    ok = ok && worst_b <= 1e-4;
    // Adam on the golden gradients from the initial weights (a first step moves every weight by about
    // lr * sign(g), so it is compared on identical gradients, as grasp's own test does).
    load_weights(net, weights);
    for (Param& p : net.params()) {
      memory u(p.user_md, eng(), const_cast<float*>(step_gold.at("grad." + p.name).data.data()));
      reorder_now(u, p.g);
    }
    net.opt.run(net.strm);
    double worst_w = 0;
    for (Param& p : net.params()) {
      const auto& g = step_gold.at("after_adam." + p.name).data;
      const auto w = net.get(p.w, p.user_md);
      worst_w = std::max(worst_w, max_abs(w.data(), g.data(), g.size()));
    }
    std::printf("Adam step (golden gradients) vs PyTorch: max |diff| %.3g %s\n", worst_w, worst_w <= 1e-5 ? "OK" : "FAIL (> 1e-5)");
    ok = ok && worst_w <= 1e-5;
  }
  std::printf("parity: %s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}

// ---------------------------------------------------------------------------------------------

void fill_normal(const memory& m, uint64_t seed, float lo = 0, float hi = 0, bool uniform = false) {
  std::mt19937_64 gen(seed);
  float* p = fptr(m);
  const size_t n = nfloats(m.get_desc());
  std::normal_distribution<float> nd(0.f, 1.f);
  std::uniform_real_distribution<float> ud(lo, hi);
  for (size_t i = 0; i < n; ++i) p[i] = uniform ? ud(gen) : nd(gen);
}

// A training net with random weights, input and a valid target (pos 0..1, cos/sin -1..1, width 0..1).
void prepare_train(GinNetDnnl& net) {
  net.init_random(0);
  fill_normal(net.input(), 1);
  for (int i = 0; i < 4; ++i) fill_normal(net.targets()[i], 10 + i, i == 1 || i == 2 ? -1.f : 0.f, 1.f, true);
}

int g_size = 224;

void BM_OneDnnGinnetTrainStep(benchmark::State& state) {
  GinNetDnnl net(static_cast<int>(state.range(0)), g_size, true);
  prepare_train(net);
  net.train_step();  // warm-up: first-touch, oneDNN's JIT and scratchpads
  for (auto _ : state) net.train_step();
  state.counters["omp_threads"] = omp_get_max_threads();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  state.counters["peak_rss_mb"] = static_cast<double>(ru.ru_maxrss) / 1024.0;  // process peak (kB -> MiB)
  state.SetLabel("oneDNN " + std::to_string(dnnl_version()->major) + "." + std::to_string(dnnl_version()->minor) + "." +
                 std::to_string(dnnl_version()->patch) + " fp32, " + std::to_string(g_size) + "px, layout " +
                 layout_name(layout_from_env()) + ", Adam included, dropout skipped");
}
BENCHMARK(BM_OneDnnGinnetTrainStep)->Arg(8)->Unit(benchmark::kSecond)->UseRealTime();

void BM_OneDnnGinnetInfer(benchmark::State& state) {
  GinNetDnnl net(static_cast<int>(state.range(0)), g_size, false);
  net.init_random(0);
  fill_normal(net.input(), 2);
  net.infer();
  for (auto _ : state) net.infer();
  state.counters["omp_threads"] = omp_get_max_threads();
  state.SetLabel("oneDNN " + std::to_string(dnnl_version()->major) + "." + std::to_string(dnnl_version()->minor) + "." +
                 std::to_string(dnnl_version()->patch) + " fp32, " + std::to_string(g_size) + "px, layout " +
                 layout_name(layout_from_env()) + ", eval mode");
}
BENCHMARK(BM_OneDnnGinnetInfer)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// Times every step of `seqs` over `runs` runs (after one warm-up) and prints them by layer and pass.
void profile(const std::string& title, GinNetDnnl& net, const std::vector<const Seq*>& seqs, int runs) {
  using Clock = std::chrono::steady_clock;
  std::vector<const Step*> steps;
  for (const Seq* s : seqs)
    for (const Step& st : s->steps) steps.push_back(&st);
  std::vector<double> ms(steps.size(), 0.0);
  for (int r = -1; r < runs; ++r)
    for (size_t i = 0; i < steps.size(); ++i) {
      const auto t0 = Clock::now();
      if (steps[i]->fn) {
        steps[i]->fn();
      } else {
        steps[i]->prim.execute(net.strm, steps[i]->args);
      }
      net.strm.wait();
      if (r >= 0) ms[i] += std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / runs;
    }
  double total = 0;
  for (double v : ms) total += v;
  std::printf("\n### %s: %.1f ms per run (mean of %d, %d threads)\n\n| layer | pass | ms | implementation |\n|---|---|---:|---|\n",
              title.c_str(), total, runs, omp_get_max_threads());
  // merge steps with the same layer and pass (e.g. several reorders)
  std::vector<std::pair<std::string, std::string>> order;
  std::map<std::pair<std::string, std::string>, std::pair<double, std::string>> acc;
  for (size_t i = 0; i < steps.size(); ++i) {
    std::string pass = steps[i]->pass.rfind("reorder", 0) == 0 ? "reorders" : steps[i]->pass;
    const auto key = std::make_pair(steps[i]->layer, pass);
    if (!acc.count(key)) order.push_back(key), acc[key] = {0.0, steps[i]->impl};
    acc[key].first += ms[i];
  }
  for (const auto& k : order)
    std::printf("| %s | %s | %.2f | %s |\n", k.first.c_str(), k.second.c_str(), acc[k].first, acc[k].second.c_str());
  // by kind of pass
  std::map<std::string, double> by_pass;
  for (size_t i = 0; i < steps.size(); ++i) {
    std::string layer = steps[i]->layer, pass = steps[i]->pass;
    std::string kind = pass.rfind("reorder", 0) == 0 ? "reorders" : pass;
    const bool conv = layer.find("conv") != std::string::npos || layer.find("_output") != std::string::npos;
    if (conv && (pass == "forward" || pass == "weight grad" || pass == "input grad")) kind = "conv/deconv " + pass;
    else if (layer.find("bn") == 0) kind = "batch norm " + pass;
    by_pass[kind] += ms[i];
  }
  std::printf("\n| by kind | ms |\n|---|---:|\n");
  for (const auto& [k, v] : by_pass) std::printf("| %s | %.1f |\n", k.c_str(), v);
}

int run_profile(int batch) {
  GinNetDnnl train(batch, g_size, true);
  prepare_train(train);
  std::printf("GI-NNet in oneDNN %d.%d.%d, %d threads, layout %s; layers (training, batch %d, %dpx):\n",
              dnnl_version()->major, dnnl_version()->minor, dnnl_version()->patch, omp_get_max_threads(),
              layout_name(layout_from_env()), batch, g_size);
  for (const auto& l : train.shape_lines) std::printf("  %s\n", l.c_str());
  profile("training step, batch " + std::to_string(batch), train, train.sequences(), 3);
  GinNetDnnl infer(1, g_size, false);
  infer.init_random(0);
  fill_normal(infer.input(), 2);
  std::printf("\nlayers (inference, batch 1):\n");
  for (const auto& l : infer.shape_lines) std::printf("  %s\n", l.c_str());
  profile("inference, batch 1", infer, {&infer.fwd}, 10);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<char*> rest = {argv[0]};
    bool parity = false, prof = false;
    std::string shared, fixtures;
    int batch = 8;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&](const std::string& flag) -> std::string {
        if (a.rfind(flag + "=", 0) == 0) return a.substr(flag.size() + 1);
        if (i + 1 < argc) return argv[++i];
        throw std::invalid_argument(flag + " needs a value");
      };
      if (a == "--parity") {
        parity = true;
        if (i + 1 < argc && argv[i + 1][0] != '-') shared = argv[++i];
      } else if (a.rfind("--fixtures", 0) == 0) {
        fixtures = value("--fixtures");
      } else if (a == "--profile") {
        prof = true;
      } else if (a.rfind("--size", 0) == 0) {
        g_size = std::stoi(value("--size"));
      } else if (a.rfind("--batch", 0) == 0) {
        batch = std::stoi(value("--batch"));
      } else if (a == "--help" || a == "-h") {
        std::printf(
            "onednn_ginnet: the GI-NNet training step and inference in oneDNN (Google Benchmark)\n"
            "  onednn_ginnet [--size S] [Google Benchmark flags, e.g. --benchmark_format=json]\n"
            "  onednn_ginnet --parity [SHARED_DIR] [--fixtures DIR]   check against the PyTorch golden fixtures\n"
            "      (SHARED_DIR default $GRASP_SHARED_DIR or ../shared; DIR default tests/fixtures: the float64 stem gradients)\n"
            "  onednn_ginnet --profile [--batch N] [--size S]   time every primitive per layer and pass\n");
        benchmark::PrintDefaultHelp();
        return 0;
      } else {
        rest.push_back(argv[i]);
      }
    }
    if (parity) {
      if (shared.empty()) {
        const char* env = std::getenv("GRASP_SHARED_DIR");
        shared = env && *env ? env : "../shared";
      }
      if (fixtures.empty()) fixtures = "tests/fixtures";
      if (!std::ifstream(fixtures + "/ginnet_train_step_f64_stem.safetensors")) fixtures.clear();
      return run_parity(shared, fixtures);
    }
    if (prof) return run_profile(batch);
    int n = static_cast<int>(rest.size());
    benchmark::Initialize(&n, rest.data());
    if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
  } catch (const dnnl::error& e) {
    std::fprintf(stderr, "onednn_ginnet: oneDNN error %d: %s\n", static_cast<int>(e.status), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "onednn_ginnet: %s\n", e.what());
    return 2;
  }
}
