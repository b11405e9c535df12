// evaluate_model / crop_input / predict_grasps: reference decisions on real images, the dataset's
// normalisation for arbitrary crops, channel selection, callbacks, mode restoring and bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "data/cornell.h"
#include "data/fixture_dataset.h"
#include "eval/eval_run.h"
#include "nn/checkpoint.h"
#include "nn/models/factory.h"
#include "support/shared.h"

using namespace grasp;

namespace {

nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

const nlohmann::json& reference_image(const nlohmann::json& ref, const std::string& id) {
  for (const auto& r : ref["per_image"])
    if (r["id"] == id) return r;
  ADD_FAILURE() << "no reference entry for " << id;
  static const nlohmann::json none;
  return none;
}

std::shared_ptr<nn::GraspModel> tiny_model(int input_channels) {
  nn::ModelConfig c;
  c.arch = "grconvnet";
  c.channel_size = 4;
  c.input_channels = input_channels;
  return nn::make_model(c);
}

}  // namespace

TEST(EvalRun, InputChannelsFollowTheModel) {
  nn::ModelConfig c;
  c.input_channels = 4;
  EXPECT_EQ(eval::input_channels_for(c), data::InputChannels::kRgbd);
  c.input_channels = 3;
  EXPECT_EQ(eval::input_channels_for(c), data::InputChannels::kRgb);
  c.input_channels = 1;
  EXPECT_EQ(eval::input_channels_for(c), data::InputChannels::kDepth);
  c.input_channels = 2;
  EXPECT_THROW(eval::input_channels_for(c), Error);
}

// crop_input at the GT centre reproduces make_sample's input exactly, for every channel choice.
TEST(EvalRun, CropInputMatchesDatasetSample) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const data::CornellDataset ds(root);
  for (const std::string id : {"pcd0100", "pcd0137"}) {
    const size_t i = ds.index_of(id);
    const auto images = ds.images(i);
    const PointRC centre = data::grasp_center(ds.rects(i));
    for (auto ch : {data::InputChannels::kRgbd, data::InputChannels::kRgb, data::InputChannels::kDepth}) {
      data::SampleOptions so;
      so.channels = ch;
      const data::Sample s = data::make_sample(ds, i, {}, so);
      const eval::CroppedInput c = eval::crop_input(images->rgb, images->depth, centre, 224, ch);
      EXPECT_EQ(c.top, s.crop_top) << id;
      EXPECT_EQ(c.left, s.crop_left) << id;
      EXPECT_EQ(c.channels, s.channels);
      ASSERT_EQ(c.input.size(), s.input.size());
      size_t differing = 0;
      for (size_t k = 0; k < c.input.size(); ++k) differing += c.input[k] != s.input[k];
      EXPECT_EQ(differing, 0u) << id << " " << data::to_string(ch);
      EXPECT_EQ(cv::norm(c.rgb, s.rgb, cv::NORM_INF), 0.0) << id;
    }
  }
}

TEST(EvalRun, CropInputClampsInsideTheImageAndRejectsBadImages) {
  cv::Mat rgb(300, 400, CV_8UC3, cv::Scalar(10, 20, 30)), depth(300, 400, CV_32F, cv::Scalar(0.7));
  auto c = eval::crop_input(rgb, depth, {0, 0}, 224, data::InputChannels::kRgbd);
  EXPECT_EQ(c.top, 0);
  EXPECT_EQ(c.left, 0);
  c = eval::crop_input(rgb, depth, {299, 399}, 224, data::InputChannels::kRgbd);
  EXPECT_EQ(c.top, 300 - 224);
  EXPECT_EQ(c.left, 400 - 224);
  c = eval::crop_input(rgb, depth, {150.9, 200.9}, 224, data::InputChannels::kRgbd);  // truncated like the reference
  EXPECT_EQ(c.top, 150 - 112);
  EXPECT_EQ(c.left, 200 - 112);
  ASSERT_EQ(c.input.size(), 4u * 224 * 224);
  EXPECT_FLOAT_EQ(c.input[0], 0.0f);  // constant depth minus its mean
  EXPECT_NEAR(c.input[224 * 224], 10 / 255.0 - 20 / 255.0, 1e-6);  // R minus the scalar RGB mean
  EXPECT_THROW(eval::crop_input(rgb(cv::Rect(0, 0, 200, 200)), depth(cv::Rect(0, 0, 200, 200)), {100, 100}, 224,
                                data::InputChannels::kRgbd),
               Error);
  EXPECT_THROW(eval::crop_input(rgb, depth(cv::Rect(0, 0, 300, 299)), {100, 100}, 224, data::InputChannels::kRgbd),
               Error);
  cv::Mat depth16(300, 400, CV_16U, cv::Scalar(700));
  EXPECT_THROW(eval::crop_input(rgb, depth16, {100, 100}, 224, data::InputChannels::kRgbd), Error);
  // An RGB-only input needs no depth image: the same crop and input as with one.
  const auto with_depth = eval::crop_input(rgb, depth, {150, 200}, 224, data::InputChannels::kRgb);
  const auto without = eval::crop_input(rgb, cv::Mat(), {150, 200}, 224, data::InputChannels::kRgb);
  EXPECT_EQ(without.top, with_depth.top);
  EXPECT_EQ(without.left, with_depth.left);
  EXPECT_EQ(without.input, with_depth.input);
  EXPECT_THROW(eval::crop_input(rgb, cv::Mat(), {150, 200}, 224, data::InputChannels::kRgbd), Error);
  EXPECT_THROW(eval::crop_input(rgb, cv::Mat(), {150, 200}, 224, data::InputChannels::kDepth), Error);
}

// The library path gives the reference's top-1 decisions and grasps on real images.
TEST(EvalRun, EvaluateModelMatchesReferenceOnRealImages) {
  GRASP_SHARED_FILE(root, "data/cornell");
  GRASP_SHARED_FILE(weights, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(golden, "golden/reference_eval_ginnet_authors_epoch06.json");
  const data::CornellDataset ds(root);
  nn::ModelOverrides o;
  o.arch = "ginnet";
  auto model = nn::load_model(weights, o);
  const nlohmann::json ref = read_json(golden);
  std::vector<size_t> indices;
  for (const std::string id : {"pcd0100", "pcd0101", "pcd0102", "pcd0103"}) indices.push_back(ds.index_of(id));
  eval::EvalRunOptions opts;
  opts.label = "authors";
  opts.split = "ids";
  const eval::EvalResult res = eval::evaluate_model(*model, ds, indices, opts);
  ASSERT_EQ(res.images(), 4);
  EXPECT_EQ(res.checkpoint, "authors");
  EXPECT_EQ(res.dataset, "cornell");
  EXPECT_EQ(res.split, "ids");
  for (const eval::ImageResult& r : res.per_image) {
    const auto& want = reference_image(ref, r.id);
    EXPECT_EQ(r.success, want["success"].get<bool>()) << r.id;
    EXPECT_NEAR(r.max_iou, want["max_iou"].get<double>(), 1e-6) << r.id;
    ASSERT_TRUE(r.grasp) << r.id;
    EXPECT_EQ(r.grasp->center.r, want["grasp"]["center_rc"][0].get<double>()) << r.id;
    EXPECT_EQ(r.grasp->center.c, want["grasp"]["center_rc"][1].get<double>()) << r.id;
    EXPECT_NEAR(r.grasp->angle, want["grasp"]["angle"].get<double>(), 1e-4) << r.id;
    EXPECT_NEAR(r.grasp->length, want["grasp"]["length"].get<double>(), 1e-2) << r.id;
    EXPECT_GT(r.forward_ms, 0);
    EXPECT_GE(r.total_ms, r.forward_ms);
  }
}

// predict_grasps on the full image, cropped at the GT centre, finds eval's grasp shifted by the crop origin.
TEST(EvalRun, PredictGraspsReturnsFullImageCoordinates) {
  GRASP_SHARED_FILE(root, "data/cornell");
  GRASP_SHARED_FILE(weights, "weights/grconvnet3_ch16_epoch30.safetensors");
  GRASP_SHARED_FILE(golden, "golden/reference_eval_grconvnet3_ch16_epoch30.json");
  const data::CornellDataset ds(root);
  nn::ModelOverrides o;
  o.arch = "grconvnet";
  auto model = nn::load_model(weights, o);
  model->train();  // predict_grasps must switch to eval mode (dropout, BN statistics) and back
  const size_t i = ds.index_of("pcd0101");
  const auto images = ds.images(i);
  const data::Sample s = data::make_sample(ds, i);
  eval::EvalOptions opts;
  opts.detect.peaks.num_peaks = 3;
  const eval::PredictResult p =
      eval::predict_grasps(*model, images->rgb, images->depth, data::grasp_center(ds.rects(i)), opts);
  EXPECT_EQ(p.crop.top, s.crop_top);
  EXPECT_EQ(p.crop.left, s.crop_left);
  ASSERT_GE(p.grasps.size(), 1u);
  EXPECT_LE(p.grasps.size(), 3u);
  const nlohmann::json ref = read_json(golden);
  const auto& want = reference_image(ref, "pcd0101")["grasp"];
  EXPECT_EQ(p.grasps[0].center.r, want["center_rc"][0].get<double>() + s.crop_top);
  EXPECT_EQ(p.grasps[0].center.c, want["center_rc"][1].get<double>() + s.crop_left);
  EXPECT_NEAR(p.grasps[0].angle, want["angle"].get<double>(), 1e-4);
  for (size_t k = 1; k < p.grasps.size(); ++k) EXPECT_LE(p.grasps[k].quality, p.grasps[k - 1].quality);
  EXPECT_EQ(p.maps.q.rows, 224);
  EXPECT_TRUE(model->is_training());
}

// On a synthetic tree: the data channels follow the model, the callback sees every image in order,
// the model's training mode is restored, and bad indices / channel choices are rejected.
TEST(EvalRun, EvaluateModelChannelsCallbackAndModeRestore) {
  grasp::testing::Scratch dir("eval_run");
  grasp::testing::write_cornell_fixture(dir.path(), 3);
  const data::CornellDataset ds(dir.path());
  auto model = tiny_model(1);
  model->train();
  std::vector<size_t> seen;
  std::vector<int> channels;
  int last_correct = -1;
  const std::vector<size_t> indices = {2, 0, 1};
  const eval::EvalResult res =
      eval::evaluate_model(*model, ds, indices, {}, [&](const eval::EvalImageEvent& e) {
        EXPECT_EQ(e.total, 3u);
        EXPECT_EQ(e.position, seen.size() + 1);
        seen.push_back(e.sample.index);
        channels.push_back(e.sample.channels);
        EXPECT_EQ(e.sample.id, e.result.id);
        EXPECT_EQ(e.maps.q.rows, 224);
        EXPECT_GE(e.correct_so_far, last_correct);
        last_correct = e.correct_so_far;
      });
  EXPECT_EQ(seen, indices);
  EXPECT_EQ(channels, (std::vector<int>{1, 1, 1}));
  EXPECT_TRUE(model->is_training());
  ASSERT_EQ(res.images(), 3);
  EXPECT_EQ(res.per_image[0].id, ds.id(2));
  EXPECT_EQ(last_correct, res.correct());

  model->eval();
  eval::EvalRunOptions rgbd;
  rgbd.channels = data::InputChannels::kRgbd;
  EXPECT_THROW(eval::evaluate_model(*model, ds, {0}, rgbd), Error);
  EXPECT_THROW(eval::evaluate_model(*model, ds, {7}), Error);
  EXPECT_FALSE(model->is_training());  // restored after the throw too

  auto rgb_model = tiny_model(3);
  const eval::EvalResult rgb = eval::evaluate_model(*rgb_model, ds, {0}, {}, [](const eval::EvalImageEvent& e) {
    EXPECT_EQ(e.sample.channels, 3);
  });
  EXPECT_EQ(rgb.images(), 1);
}

// Batching changes nothing but float rounding: the same maps (within 1e-5) and decisions per image.
TEST(EvalRun, BatchSizeDoesNotChangeResults) {
  grasp::testing::Scratch dir("eval_batch");
  grasp::testing::write_cornell_fixture(dir.path(), 3, 11);
  const data::CornellDataset ds(dir.path());
  auto model = tiny_model(4);
  std::vector<std::vector<float>> q1, q3;
  eval::EvalRunOptions one, three;
  three.batch_size = 3;
  const auto r1 = eval::evaluate_model(*model, ds, {0, 1, 2}, one, [&](const eval::EvalImageEvent& e) {
    q1.push_back(e.maps.q.data);
  });
  const auto r3 = eval::evaluate_model(*model, ds, {0, 1, 2}, three, [&](const eval::EvalImageEvent& e) {
    q3.push_back(e.maps.q.data);
  });
  ASSERT_EQ(r1.images(), 3);
  ASSERT_EQ(r3.images(), 3);
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_EQ(q1[i].size(), q3[i].size());
    double diff = 0;
    for (size_t k = 0; k < q1[i].size(); ++k) diff = std::max(diff, double(std::abs(q1[i][k] - q3[i][k])));
    EXPECT_LT(diff, 1e-5) << i;
    EXPECT_EQ(r1.per_image[i].id, r3.per_image[i].id);
    EXPECT_EQ(r1.per_image[i].success, r3.per_image[i].success);
    EXPECT_EQ(r1.per_image[i].grasps.size(), r3.per_image[i].grasps.size());
  }
  eval::EvalRunOptions zero;
  zero.batch_size = 0;
  EXPECT_THROW(eval::evaluate_model(*model, ds, {0}, zero), Error);
}
