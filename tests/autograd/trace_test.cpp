// The op trace: what ops note (name, operands, output, attributes), pausing, nesting, and quantize_rows.
#include <gtest/gtest.h>

#include <algorithm>

#include "autograd/grad_mode.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

using namespace grasp::ag;

TEST(OpTrace, NotesEachOpWithItsOperandsAndAttributes) {
  std::mt19937_64 gen(1);
  const Tensor x = Tensor::randn({1, 2, 6, 6}, gen), w = Tensor::randn({3, 2, 3, 3}, gen), b = Tensor::randn({3}, gen);
  OpTrace trace;
  NoGradGuard ng;
  const Tensor y = conv2d(x, w, b, {2, 1});
  const Tensor z = relu(y).reshape({1, 27});
  ASSERT_EQ(trace.ops.size(), 3u);
  EXPECT_EQ(trace.ops[0].op, "conv2d");
  EXPECT_EQ(trace.ops[0].inputs.size(), 3u);
  EXPECT_EQ(trace.ops[0].inputs[0].impl(), x.impl());
  EXPECT_EQ(trace.ops[0].inputs[1].impl(), w.impl());
  EXPECT_EQ(trace.ops[0].output.impl(), y.impl());
  EXPECT_EQ(trace.ops[0].attr_int("stride"), 2);
  EXPECT_EQ(trace.ops[0].attr_int("padding"), 1);
  EXPECT_EQ(trace.ops[1].op, "relu");
  EXPECT_EQ(trace.ops[1].inputs[0].impl(), y.impl());
  EXPECT_EQ(trace.ops[2].op, "reshape");
  EXPECT_EQ(trace.ops[2].attr_ints("shape"), (Shape{1, 27}));
  EXPECT_EQ(trace.ops[2].output.impl(), z.impl());
  EXPECT_THROW(trace.ops[0].attr_int("missing"), grasp::Error);
  EXPECT_THROW(trace.ops[2].attr_int("shape"), grasp::Error);  // integers, not an integer
}

TEST(OpTrace, NothingIsNotedWithoutATraceOrWhilePaused) {
  const Tensor x = Tensor::ones({2, 3});
  relu(x);  // no trace alive: nothing to note into
  OpTrace trace;
  {
    TracePause pause;
    EXPECT_FALSE(tracing());
    relu(x);
  }
  EXPECT_TRUE(tracing());
  sum(x, {1});  // made of detach, a reduction and a reshape: one op
  ASSERT_EQ(trace.ops.size(), 1u);
  EXPECT_EQ(trace.ops[0].op, "sum");
  EXPECT_EQ(trace.ops[0].attr_ints("axes"), (std::vector<int64_t>{1}));
  EXPECT_EQ(trace.ops[0].attr_int("keepdim"), 0);
}

TEST(OpTrace, TheInnermostTraceRecordsAndTheOuterOneResumes) {
  const Tensor x = Tensor::ones({4});
  OpTrace outer;
  tanh(x);
  {
    OpTrace inner;
    sigmoid(x);
    EXPECT_EQ(inner.ops.size(), 1u);
  }
  exp(x);
  ASSERT_EQ(outer.ops.size(), 2u);
  EXPECT_EQ(outer.ops[0].op, "tanh");
  EXPECT_EQ(outer.ops[1].op, "exp");
}

TEST(OpTrace, BatchNormNotesItsRunningStatisticsAsOperands) {
  const Tensor x = Tensor::ones({2, 3, 2, 2}), w = Tensor::ones({3}), b = Tensor::zeros({3});
  Tensor rm = Tensor::zeros({3}), rv = Tensor::ones({3});
  OpTrace trace;
  const Tensor y = batch_norm2d(x, w, b, rm, rv, {false, 0.1f, 1e-3f});
  // (it also notes the detached copies it saves for backward: values no output depends on)
  const auto bn = std::find_if(trace.ops.begin(), trace.ops.end(), [](const TracedOp& op) { return op.op == "batch_norm2d"; });
  ASSERT_NE(bn, trace.ops.end());
  EXPECT_EQ(bn->output.impl(), y.impl());
  ASSERT_EQ(bn->inputs.size(), 5u);
  EXPECT_EQ(bn->inputs[3].impl(), rm.impl());
  EXPECT_EQ(bn->inputs[4].impl(), rv.impl());
  EXPECT_NEAR(bn->attr_real("eps"), 1e-3, 1e-9);
  EXPECT_EQ(bn->attr_int("training"), 0);
}

TEST(QuantizeRows, IsTheNearestRowGatherAndNotesOneOp) {
  std::mt19937_64 gen(5);
  const Tensor z = Tensor::randn({40, 4}, gen), codebook = Tensor::randn({7, 4}, gen);
  std::vector<int64_t> idx;
  OpTrace trace;
  const Tensor q = quantize_rows(z, codebook, &idx);
  ASSERT_EQ(trace.ops.size(), 1u);
  EXPECT_EQ(trace.ops[0].op, "quantize_rows");
  EXPECT_EQ(idx, nearest_codes(z, codebook));
  ASSERT_EQ(q.shape(), (Shape{40, 4}));
  for (int64_t i = 0; i < 40; ++i)
    for (int64_t c = 0; c < 4; ++c) EXPECT_EQ(q.at({i, c}), codebook.at({idx[i], c}));
  EXPECT_FALSE(q.requires_grad());
}
