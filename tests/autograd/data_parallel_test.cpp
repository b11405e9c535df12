// Ops under a data-parallel context: dropout masks follow the global sample index, and
// synchronised batch norm computes the global batch's statistics and gradients.
#include "autograd/data_parallel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "autograd/autograd.h"

using namespace grasp;
using namespace grasp::ag;

namespace {

// Samples [from, to) of x [N, ...] as a new tensor.
Tensor samples(const Tensor& x, int64_t from, int64_t to) {
  const int64_t per = x.numel() / x.size(0);
  std::vector<float> v(x.data() + from * per, x.data() + to * per);
  Shape s = x.shape();
  s[0] = to - from;
  return Tensor::from_vector(s, std::move(v));
}

float max_abs_diff(const Tensor& a, const Tensor& b) {
  EXPECT_EQ(a.shape(), b.shape());
  const auto va = a.to_vector(), vb = b.to_vector();
  float m = 0;
  for (size_t i = 0; i < va.size(); ++i) m = std::max(m, std::fabs(va[i] - vb[i]));
  return m;
}

}  // namespace

TEST(DataParallelOps, DropoutMaskOfAShardIsTheSliceOfTheGlobalBatchsMask) {
  std::mt19937_64 data(3);
  const Tensor x = Tensor::randn({4, 3, 5, 5}, data);
  std::mt19937_64 g_all(7), g_shard(7), g_rank_blind(7);
  const Tensor all = dropout(x, 0.5f, true, g_all);
  Tensor shard, blind;
  {
    DataParallelScope scope({});
    scope.set_batch_offset(2);  // this process computes samples 2 and 3 of the global batch
    shard = dropout(samples(x, 2, 4), 0.5f, true, g_shard);
  }
  blind = dropout(samples(x, 2, 4), 0.5f, true, g_rank_blind);  // no context: a mask of its own
  EXPECT_EQ(max_abs_diff(shard, samples(all, 2, 4)), 0.f);
  EXPECT_GT(max_abs_diff(blind, samples(all, 2, 4)), 0.f) << "without the offset the masks must differ";
  EXPECT_EQ(data_parallel().batch_offset, 0) << "the scope restores the context";

  // The fused dropout + convolution, forward and input gradient, the same way.
  const Tensor w = Tensor::randn({2, 3, 3, 3}, data), b = Tensor::randn({2}, data);
  std::mt19937_64 c_all(9), c_shard(9);
  Tensor xa = x.clone(), xs = samples(x, 1, 3);
  xa.set_requires_grad(true);
  xs.set_requires_grad(true);
  const Tensor ya = dropout_conv2d(xa, 0.3f, true, c_all, w, b, {1, 1});
  sum(ya).backward();
  Tensor ys;
  {
    DataParallelScope scope({});
    scope.set_batch_offset(1);
    ys = dropout_conv2d(xs, 0.3f, true, c_shard, w, b, {1, 1});
  }
  sum(ys).backward();
  EXPECT_LT(max_abs_diff(ys, samples(ya, 1, 3)), 1e-6f);
  EXPECT_LT(max_abs_diff(xs.grad(), samples(xa.grad(), 1, 3)), 1e-6f);

  // Two mask groups on the direct path (2x2, its keep bits written per shard) the same way.
  const Tensor w2 = Tensor::randn({2, 3, 2, 2}, data), b2 = Tensor::randn({2}, data);
  std::mt19937_64 h_all(10), h_shard(10);
  const Tensor za = dropout_conv2d(x, 0.3f, true, h_all, w2, b2, {}, 2);
  Tensor zs;
  {
    DataParallelScope scope({});
    scope.set_batch_offset(1);
    zs = dropout_conv2d(samples(x, 1, 3), 0.3f, true, h_shard, w2, b2, {}, 2);
  }
  EXPECT_EQ(max_abs_diff(zs, samples(za, 1, 3)), 0.f);
}

namespace {

// Sums across two threads standing in for two processes: each call waits for the other's.
class TwoPartySum {
 public:
  void operator()(double* v, size_t n) {
    std::unique_lock<std::mutex> lock(m_);
    const int round = round_;
    if (arrived_ == 0) acc_.assign(v, v + n);
    else for (size_t i = 0; i < n; ++i) acc_[i] += v[i];
    if (++arrived_ == 2) {
      arrived_ = 0;
      result_ = acc_;
      ++round_;
      cv_.notify_all();
    } else {
      cv_.wait(lock, [&] { return round_ != round; });
    }
    std::copy(result_.begin(), result_.end(), v);
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<double> acc_, result_;
  int arrived_ = 0, round_ = 0;
};

struct BnResult {
  Tensor y, gx, gw, gb, running_mean, running_var;
};

// batch_norm2d in training mode on x with d loss / d y = upstream (weights and statistics fixed).
BnResult batch_norm_step(const Tensor& x, const Tensor& upstream) {
  Tensor xi = x.clone(), w = Tensor::from_vector({3}, {0.5f, -1.2f, 2.f}), b = Tensor::from_vector({3}, {0.1f, 0.f, -0.3f});
  xi.set_requires_grad(true);
  w.set_requires_grad(true);
  b.set_requires_grad(true);
  Tensor rm = Tensor::zeros({3}), rv = Tensor::ones({3});
  Tensor y = batch_norm2d(xi, w, b, rm, rv);
  sum(mul(y, upstream)).backward();
  return {y, xi.grad(), w.grad(), b.grad(), rm, rv};
}

}  // namespace

// Two "processes" (threads) with different shards x1, x2 and a reducer that sums across them are
// the batch [x1; x2]: each shard's output, input gradient and running statistics are the whole
// batch's; the weight and bias gradients of the two shards add up to the whole batch's.
TEST(DataParallelOps, SynchronisedBatchNormIsTheGlobalBatchsBatchNorm) {
  std::mt19937_64 gen(5);
  const Tensor x = Tensor::randn({4, 3, 4, 4}, gen, 0.5f, 2.f);
  const Tensor r = Tensor::randn({4, 3, 4, 4}, gen);  // d loss / d y
  const BnResult whole = batch_norm_step(x, r);

  auto two_party = std::make_shared<TwoPartySum>();
  DataParallelContext c;
  c.sync_batch_norm = [two_party](double* v, size_t n) { (*two_party)(v, n); };
  BnResult part[2];
  {
    DataParallelScope scope(c);
    std::thread first([&] { part[0] = batch_norm_step(samples(x, 0, 1), samples(r, 0, 1)); });
    std::thread second([&] { part[1] = batch_norm_step(samples(x, 1, 4), samples(r, 1, 4)); });  // uneven shards
    first.join();
    second.join();
  }
  const int64_t bounds[3] = {0, 1, 4};
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(k);
    EXPECT_LT(max_abs_diff(part[k].y, samples(whole.y, bounds[k], bounds[k + 1])), 1e-5f) << "output";
    EXPECT_LT(max_abs_diff(part[k].gx, samples(whole.gx, bounds[k], bounds[k + 1])), 1e-5f) << "input gradient";
    EXPECT_LT(max_abs_diff(part[k].running_mean, whole.running_mean), 1e-6f);
    EXPECT_LT(max_abs_diff(part[k].running_var, whole.running_var), 1e-5f) << "unbiased over the global count";
  }
  EXPECT_LT(max_abs_diff(add(part[0].gw, part[1].gw), whole.gw), 1e-4f) << "weight gradient: a sum of the shards'";
  EXPECT_LT(max_abs_diff(add(part[0].gb, part[1].gb), whole.gb), 1e-4f) << "bias gradient: a sum of the shards'";

  // Each shard alone (no reducer) normalises with its own statistics: not the whole batch's.
  const BnResult alone = batch_norm_step(samples(x, 1, 4), samples(r, 1, 4));
  EXPECT_GT(max_abs_diff(alone.y, samples(whole.y, 1, 4)), 1e-3f);
  EXPECT_GT(max_abs_diff(alone.gx, samples(whole.gx, 1, 4)), 1e-3f);
}
