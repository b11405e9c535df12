// Whole-path Jacquard evaluation parity: both released checkpoints on the 8 shared views against
// the reference's per-view decisions, IoUs and top-1 grasps (golden/reference_eval_jacquard_*.json).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>

#include <nlohmann/json.hpp>

#include "autograd/grad_mode.h"
#include "autograd/tensor.h"
#include "data/jacquard.h"
#include "data/resize_reference.h"
#include "eval/eval_run.h"
#include "nn/checkpoint.h"
#include "support/shared.h"

using namespace grasp;

namespace {

struct JacquardCase {
  const char* weights;
  const char* arch;
  const char* reference;
};

const JacquardCase kGinnet{"weights/ginnet_authors_epoch06.safetensors", "ginnet",
                           "golden/reference_eval_jacquard_ginnet_authors_epoch06.json"};
const JacquardCase kGrconvnet{"weights/grconvnet3_ch16_epoch30.safetensors", "grconvnet",
                              "golden/reference_eval_jacquard_grconvnet3_ch16_epoch30.json"};

// How close a result must be to the reference entry.
struct Tolerance {
  double iou, angle, length;
};

// The golden files' anti-aliasing kernel: ours with exp(-1 / (2 sigma^2)) one ulp lower (see
// tests/data/jacquard_parity_test.cpp, which shows it reproduces every golden RGB value).
double golden_kernel_exp(double x) {
  const double sigma = (1024.0 / 224.0 - 1) / 2;
  const double e = std::exp(x);
  return x == -0.5 / (sigma * sigma) ? std::nextafter(e, 0.0) : e;
}

// make_sample's input with the RGB channels resized by the golden kernel instead of ours.
std::vector<float> input_with_golden_kernel(const data::JacquardDataset& ds, size_t index, const data::Sample& s) {
  constexpr size_t kSize = 224, kPlane = kSize * kSize;
  const std::vector<double> kernel =
      data::reference_gaussian_kernel(data::reference_antialias_sigma(1024, 224), 4.0, golden_kernel_exp);
  const cv::Mat rgb = data::resize_reference(ds.images(index)->rgb, {224, 224}, kernel, kernel);
  std::vector<float> input = s.input;
  double sum = 0;
  for (size_t r = 0; r < kSize; ++r)
    for (size_t c = 0; c < kSize; ++c)
      for (size_t k = 0; k < 3; ++k) {
        const float v = static_cast<float>(rgb.at<cv::Vec3b>(int(r), int(c))[k]) / 255.0f;
        input[(1 + k) * kPlane + r * kSize + c] = v;
        sum += v;
      }
  const float mean = static_cast<float>(sum / (3.0 * kPlane));
  for (size_t i = kPlane; i < 4 * kPlane; ++i) input[i] -= mean;
  return input;
}

void expect_matches(const std::vector<eval::ImageResult>& results, const nlohmann::json& ref, const char* arch,
                    const std::function<Tolerance(const std::string&)>& tolerance) {
  ASSERT_EQ(results.size(), ref.at("per_image").size());
  int correct = 0;
  for (size_t k = 0; k < results.size(); ++k) {
    const nlohmann::json& want = ref.at("per_image").at(k);
    const eval::ImageResult& r = results[k];
    SCOPED_TRACE(std::string(arch) + " " + r.id);
    ASSERT_EQ(r.id, want.at("id").get<std::string>());
    const Tolerance tol = tolerance(r.id);
    ASSERT_TRUE(r.grasp.has_value());
    const auto& g = want.at("grasp");
    std::printf("%s %s: success %d (reference %d), max IoU %.6f (%.6f), centre (%g, %g) (%g, %g), angle %+.6f (%+.6f), "
                "length %.4f (%.4f)\n",
                arch, r.id.c_str(), int(r.success), int(want.at("success").get<bool>()), r.max_iou,
                want.at("max_iou").get<double>(), r.grasp->center.r, r.grasp->center.c,
                g.at("center_rc").at(0).get<double>(), g.at("center_rc").at(1).get<double>(), r.grasp->angle,
                g.at("angle").get<double>(), r.grasp->length, g.at("length").get<double>());
    EXPECT_EQ(r.success, want.at("success").get<bool>());
    EXPECT_EQ(r.grasp->center.r, g.at("center_rc").at(0).get<double>());
    EXPECT_EQ(r.grasp->center.c, g.at("center_rc").at(1).get<double>());
    EXPECT_NEAR(r.max_iou, want.at("max_iou").get<double>(), tol.iou);
    EXPECT_NEAR(r.grasp->angle, g.at("angle").get<double>(), tol.angle);
    EXPECT_NEAR(r.grasp->length, g.at("length").get<double>(), tol.length);
    EXPECT_NEAR(r.grasp->width, g.at("width").get<double>(), tol.length / 2);
    correct += r.success;
  }
  EXPECT_EQ(correct, ref.at("correct").get<int>());
}

// The shared views, the case's checkpoint and its reference file; `model` stays null when a shared
// file is missing (the test is then skipped, or failed under GRASP_REQUIRE_SHARED).
struct OpenCase {
  nlohmann::json ref;
  std::unique_ptr<data::JacquardDataset> ds;
  std::shared_ptr<nn::GraspModel> model;
};
void open_case(const JacquardCase& c, OpenCase* out) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  GRASP_SHARED_FILE(weights, c.weights);
  GRASP_SHARED_FILE(ref_path, c.reference);
  std::ifstream in(ref_path);
  out->ref = nlohmann::json::parse(in);
  out->ds = std::make_unique<data::JacquardDataset>(root);
  nn::ModelOverrides o;
  o.arch = c.arch;
  out->model = nn::load_model(weights, o);
}

// `grasp eval`'s path (evaluate_model on make_sample): the reference's decision and top-1 centre on
// every view. On the five views of object 2f48... the IoU, angle and length match to 1e-6 / 1e-4 /
// 1e-3 as well; on object 1d78... (flat grey surfaces) the one-level RGB truncation flips of our
// correctly rounded kernel move the top-1 grasp's angle by up to 1.4e-3 rad and its length by up to
// 0.15 px, which changes its rasterised IoU by up to 4.9e-4 (measured on both models).
void expect_reference_decisions(const JacquardCase& c) {
  OpenCase oc;
  open_case(c, &oc);
  if (!oc.model) return;
  const nlohmann::json& ref = oc.ref;
  const data::JacquardDataset& ds = *oc.ds;
  auto& model = oc.model;
  std::vector<size_t> indices;
  for (const auto& e : ref.at("per_image")) indices.push_back(ds.index_of(e.at("id").get<std::string>()));
  ASSERT_EQ(indices.size(), 8u);
  const eval::EvalResult res = eval::evaluate_model(*model, ds, indices);
  expect_matches(res.per_image, ref, c.arch, [](const std::string& id) {
    const bool grey_object = id.find("_1d7830c5") != std::string::npos;
    return grey_object ? Tolerance{1e-3, 2e-3, 0.2} : Tolerance{1e-6, 1e-4, 1e-3};
  });
}

// With the golden kernel in the RGB resize, the whole path reproduces the reference on every view
// to the tolerances of the Cornell parity tests.
void expect_reference_evaluation_with_golden_kernel(const JacquardCase& c) {
  OpenCase oc;
  open_case(c, &oc);
  if (!oc.model) return;
  const nlohmann::json& ref = oc.ref;
  const data::JacquardDataset& ds = *oc.ds;
  auto& model = oc.model;
  model->eval();
  ag::NoGradGuard no_grad;
  std::vector<eval::ImageResult> results;
  for (const auto& e : ref.at("per_image")) {
    const size_t index = ds.index_of(e.at("id").get<std::string>());
    const data::Sample s = data::make_sample(ds, index);
    const ag::Tensor x = ag::Tensor::from_vector({1, 4, 224, 224}, input_with_golden_kernel(ds, index, s));
    const nn::GraspOutput y = model->forward(x);
    const auto plane = [](const ag::Tensor& t) { return eval::Map::from(t.data(), 224, 224); };
    results.push_back(eval::evaluate_image(s.id, {plane(y.pos), plane(y.cos), plane(y.sin), plane(y.width)}, s.gt));
  }
  expect_matches(results, ref, c.arch, [](const std::string&) { return Tolerance{1e-6, 1e-4, 1e-3}; });
}

}  // namespace

TEST(JacquardParity, GinnetAuthorsGivesTheReferenceDecisions) { expect_reference_decisions(kGinnet); }

TEST(JacquardParity, GrconvnetCh16GivesTheReferenceDecisions) { expect_reference_decisions(kGrconvnet); }

TEST(JacquardParity, GinnetAuthorsWithTheGoldenKernelMatchesTheReferenceExactly) {
  expect_reference_evaluation_with_golden_kernel(kGinnet);
}

TEST(JacquardParity, GrconvnetCh16WithTheGoldenKernelMatchesTheReferenceExactly) {
  expect_reference_evaluation_with_golden_kernel(kGrconvnet);
}
