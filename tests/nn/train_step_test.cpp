// Training-step parity with PyTorch: loss terms, every gradient, the Adam update, BN running stats.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "common/check.h"
#include "nn/loss.h"
#include "nn/models/factory.h"
#include "nn/optim.h"
#include "nn/serialize.h"
#include "support/compare.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::nn;
using grasp::testing::max_abs_diff;

static double rel_diff(const ag::Tensor& a, const std::vector<float>& b) {
  double num = 0, den = 0;
  for (int64_t i = 0; i < a.numel(); ++i) {
    const double d = static_cast<double>(a.data()[i]) - b[i];
    num += d * d;
    den += static_cast<double>(b[i]) * b[i];
  }
  return std::sqrt(num) / std::max(std::sqrt(den), 1e-30);
}

TEST(Parity, GINNetTrainingStep) {
  GRASP_SHARED_FILE(wpath, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(gpath, "golden/ginnet_train_step.safetensors");
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  ModelConfig c;
  auto model = make_model(c);
  load_weights(*model, wpath);
  model->train();
  model->apply([](Module& m) {
    if (auto* d = dynamic_cast<Dropout*>(&m)) d->p = 0.f;  // the golden step has every dropout off
  });
  const auto io = read_safetensors(ipath);
  const auto golden = read_safetensors(gpath);
  std::vector<float> xs, ts;
  for (const std::string id : {"pcd0100", "pcd0101"}) {
    auto x = io.at(id + ".input").to_f32(), t = io.at(id + ".target").to_f32();
    xs.insert(xs.end(), x.begin(), x.end());
    ts.insert(ts.end(), t.begin(), t.end());
  }
  ag::Tensor x = ag::Tensor::from_vector({2, 4, 224, 224}, xs), target = ag::Tensor::from_vector({2, 4, 224, 224}, ts);
  Adam adam(model->named_parameters(), AdamOptions{});
  GraspLoss loss = grasp_loss(model->forward(x), target);
  auto rel = [](float a, float b) { return std::fabs(a - b) / std::fabs(b); };
  EXPECT_LT(rel(loss.total.item(), golden.at("loss").to_f32()[0]), 1e-5);
  EXPECT_LT(rel(loss.pos.item(), golden.at("loss_pos").to_f32()[0]), 1e-5);
  EXPECT_LT(rel(loss.cos.item(), golden.at("loss_cos").to_f32()[0]), 1e-5);
  EXPECT_LT(rel(loss.sin.item(), golden.at("loss_sin").to_f32()[0]), 1e-5);
  EXPECT_LT(rel(loss.width.item(), golden.at("loss_width").to_f32()[0]), 1e-5);
  loss.total.backward();
  // Gradient tolerance: 1e-3 relative (norm of difference over norm) against the golden file for
  // every parameter, with two documented exceptions where float32 rounding, not semantics, decides:
  // - conv biases feeding a training-mode BatchNorm have a mathematically zero gradient (BN
  //   removes the mean); both engines produce rounding noise there, so we check it is negligible
  //   against the layer's weight gradient instead;
  // - the stem (conv1, bn1, conv2, bn2): the golden float32 gradients there are themselves off by
  //   0.66e-3 to 2.05e-3 from the exact gradient. scripts/train_step_f64.py recomputes the golden
  //   step in PyTorch in float64 (and float32: within 2.1e-5 of float64 on every tensor) and
  //   measures golden vs float64: conv1.weight 1.537e-3, bn1.weight 1.773e-3, bn1.bias 0.664e-3,
  //   conv2.weight 2.049e-3, bn2.bias 1.382e-3, bn2.weight 0.070e-3. So the stem is checked
  //   against those float64 gradients (tests/fixtures/ginnet_train_step_f64_stem.safetensors,
  //   written by that script) at 1e-4, and against the golden file only at 3e-3.
  const std::set<std::string> zero_grad_biases = {"conv1.bias", "conv2.bias", "conv3.bias", "conv4.bias", "conv5.bias"};
  const std::set<std::string> stem = {"conv1.weight", "bn1.weight", "bn1.bias", "conv2.weight", "bn2.weight", "bn2.bias"};
  const auto exact = read_safetensors(std::string(GRASP_SOURCE_DIR) + "/tests/fixtures/ginnet_train_step_f64_stem.safetensors");
  std::map<std::string, ag::Tensor> golden_grads;
  int checked = 0;
  for (const auto& [name, p] : model->named_parameters()) {
    ASSERT_TRUE(p.grad().defined()) << name;
    const auto g = golden.at("grad." + name).to_f32();
    golden_grads[name] = ag::Tensor::from_vector(p.shape(), g);
    ++checked;
    if (zero_grad_biases.count(name)) {
      const std::string wname = name.substr(0, name.find('.')) + ".weight";
      const auto gw = golden.at("grad." + wname).to_f32();
      double nw = 0, ours = 0, theirs = 0;
      for (float v : gw) nw += double(v) * v;
      for (int64_t i = 0; i < p.numel(); ++i) ours += double(p.grad().data()[i]) * p.grad().data()[i];
      for (float v : g) theirs += double(v) * v;
      EXPECT_LT(std::sqrt(ours), 1e-4 * std::sqrt(nw)) << name;
      EXPECT_LT(std::sqrt(theirs), 1e-4 * std::sqrt(nw)) << name;
      continue;
    }
    const double r = rel_diff(p.grad(), g);
    if (std::getenv("GRASP_VERBOSE")) std::printf("grad.%s rel %.3g\n", name.c_str(), r);
    EXPECT_LT(r, stem.count(name) ? 3e-3 : 1e-3) << "grad." << name;
    if (stem.count(name)) {
      const double r64 = rel_diff(p.grad(), exact.at("grad64." + name).to_f32());
      if (std::getenv("GRASP_VERBOSE")) std::printf("grad.%s rel to float64 %.3g\n", name.c_str(), r64);
      EXPECT_LT(r64, 1e-4) << "grad." << name << " against the float64 reference";
    }
  }
  EXPECT_EQ(checked, 100);  // 592,300 values in 100 parameter tensors
  // BatchNorm running statistics after the step: within 1e-5 absolute, or 1e-5 relative for the
  // variances, which reach 224 (float32 resolution there is 1.5e-5).
  for (const auto& [name, b] : model->named_buffers()) {
    if (name.find("running_") == std::string::npos) continue;
    const auto expected = golden.at("after_step_buffer." + name).to_f32();
    EXPECT_TRUE(max_abs_diff(b.to_vector(), expected) < 1e-5 || rel_diff(b, expected) < 1e-5)
        << name << ": max abs " << max_abs_diff(b.to_vector(), expected) << ", rel " << rel_diff(b, expected);
  }
  // The Adam update, applied to the golden gradients (a first Adam step moves every weight by
  // about lr * sign(g), so it is compared on identical gradients).
  const auto initial = read_safetensors(wpath);
  for (const auto& [name, p] : model->named_parameters()) {
    ag::Tensor w = p;
    w.copy_(to_tensor(initial.at(name)));
    w.set_grad(golden_grads[name]);
  }
  adam.step();
  for (const auto& [name, p] : model->named_parameters())
    EXPECT_LT(max_abs_diff(p.to_vector(), golden.at("after_adam." + name).to_f32()), 1e-5) << "after_adam." << name;
}

TEST(Optim, OptionsAreValidatedByName) {
  ag::Tensor p = ag::Tensor::zeros({2});
  NamedTensors params{{"w", p}};
  try {
    Adam bad(params, AdamOptions{.lr = -1.f});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'lr'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Adam(params, AdamOptions{.beta2 = 1.f}), Error);
  EXPECT_THROW(Sgd(params, SgdOptions{.momentum = -0.5f}), Error);
}

TEST(Optim, AdamAndSgdStateRoundTripGivesIdenticalSteps) {
  for (const std::string kind : {"adam", "sgd"}) {
    auto make = [&](ag::Tensor w) -> std::unique_ptr<Optimizer> {
      NamedTensors ps{{"w", w}};
      if (kind == "adam") return std::make_unique<Adam>(ps, AdamOptions{.lr = 0.1f});
      return std::make_unique<Sgd>(ps, SgdOptions{.lr = 0.1f, .momentum = 0.9f});
    };
    ag::Tensor w1 = ag::Tensor::from_vector({3}, {1, -2, 3}).set_requires_grad(true);
    auto opt1 = make(w1);
    auto grad_step = [](ag::Tensor& w, Optimizer& o) {
      w.zero_grad();
      ag::sum(ag::mul(w, w)).backward();
      o.step();
    };
    grad_step(w1, *opt1);
    grad_step(w1, *opt1);
    SafeTensorsFile f;
    f.tensors = opt1->state_dict("optim.");
    f = parse_safetensors(serialize_safetensors(f), "mem");
    ag::Tensor w2 = w1.clone().set_requires_grad(true);
    auto opt2 = make(w2);
    opt2->load_state_dict(f, "optim.");
    EXPECT_EQ(opt2->steps(), 2);
    grad_step(w1, *opt1);
    grad_step(w2, *opt2);
    EXPECT_EQ(w1.to_vector(), w2.to_vector()) << kind;
  }
}
