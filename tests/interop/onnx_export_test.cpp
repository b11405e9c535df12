// ONNX export: graph structure and names, and parity with our forward in OpenCV DNN (a runtime nobody here wrote).
#include <gtest/gtest.h>
#include <onnx/onnx_pb.h>

#include <opencv2/dnn.hpp>
#include <set>

#include "autograd/grad_mode.h"
#include "autograd/ops.h"
#include "common/paths.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "nn/models/factory.h"
#include "interop/onnx_export.h"
#include "support/compare.h"
#include "support/error_of.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::nn;
using namespace grasp::interop;
using grasp::testing::max_abs_diff;

namespace {

ModelConfig cfg(const std::string& arch, int in, int cs = 32) {
  ModelConfig c;
  c.arch = arch;
  c.input_channels = in;
  c.channel_size = cs;
  return c;
}

onnx::ModelProto parse(const OnnxExportSummary& s) {
  onnx::ModelProto m;
  EXPECT_TRUE(m.ParseFromString(s.bytes));
  return m;
}

// Our eval forward of x [N, C, H, W], no gradients.
GraspOutput forward(GraspModel& model, const ag::Tensor& x) {
  model.eval();
  ag::NoGradGuard ng;
  return model.forward(x);
}

// OpenCV DNN's outputs pos, cos, sin, width for the NCHW float input x.
std::vector<std::vector<float>> opencv_forward(const OnnxExportSummary& s, const ag::Tensor& x) {
  cv::dnn::Net net = cv::dnn::readNetFromONNX(s.bytes.data(), s.bytes.size());
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  const std::vector<int> dims(x.shape().begin(), x.shape().end());
  cv::Mat blob(static_cast<int>(dims.size()), dims.data(), CV_32F, const_cast<float*>(x.data()));
  net.setInput(blob, "x");
  std::vector<cv::Mat> outs;
  net.forward(outs, std::vector<cv::String>{"pos", "cos", "sin", "width"});
  std::vector<std::vector<float>> r;
  for (const cv::Mat& m : outs) {
    const cv::Mat c = m.isContinuous() ? m : m.clone();
    r.emplace_back(c.ptr<float>(), c.ptr<float>() + c.total());
  }
  return r;
}

void expect_parity(GraspModel& model, const OnnxExportSummary& s, const ag::Tensor& x, const std::string& what) {
  const GraspOutput ours = forward(model, x);
  const auto theirs = opencv_forward(s, x);
  ASSERT_EQ(theirs.size(), 4u);
  const std::vector<float> expect[4] = {ours.pos.to_vector(), ours.cos.to_vector(), ours.sin.to_vector(),
                                        ours.width.to_vector()};
  const char* names[4] = {"pos", "cos", "sin", "width"};
  for (int i = 0; i < 4; ++i) {
    ASSERT_EQ(theirs[i].size(), expect[i].size()) << what << " " << names[i];
    EXPECT_LT(max_abs_diff(theirs[i], expect[i]), 1e-4) << what << " " << names[i];
  }
}

// The golden Cornell inputs pcd0100 and pcd0101 ([1, 4, 224, 224] each, depth first).
std::vector<ag::Tensor> golden_inputs(const std::filesystem::path& path) {
  const auto inputs = read_safetensors(path);
  std::vector<ag::Tensor> xs;
  for (const std::string id : {"pcd0100", "pcd0101"})
    xs.push_back(ag::Tensor::from_vector({1, 4, 224, 224}, inputs.at(id + ".input").to_f32()));
  return xs;
}

}  // namespace

TEST(OnnxExport, GINNetGraphIsCheckedAndNamesWeightsByStateDictKeys) {
  auto model = make_model(cfg("ginnet", 4));
  const OnnxExportSummary s = export_onnx(*model, OnnxExportOptions{});
  const onnx::ModelProto m = parse(s);
  ASSERT_EQ(m.opset_import_size(), 1);
  EXPECT_EQ(m.opset_import(0).version(), 13);
  const onnx::GraphProto& g = m.graph();
  ASSERT_EQ(g.input_size(), 1);
  EXPECT_EQ(g.input(0).name(), "x");
  const auto& in_dims = g.input(0).type().tensor_type().shape().dim();
  ASSERT_EQ(in_dims.size(), 4);
  EXPECT_EQ(in_dims[0].dim_value(), 1);
  EXPECT_EQ(in_dims[1].dim_value(), 4);
  EXPECT_EQ(in_dims[2].dim_value(), 224);
  std::vector<std::string> outputs;
  for (const auto& o : g.output()) outputs.push_back(o.name());
  EXPECT_EQ(outputs, (std::vector<std::string>{"pos", "cos", "sin", "width"}));

  // Every parameter and BN statistic the forward reads is an initializer under its state-dict
  // name; num_batches_tracked is not read.
  std::set<std::string> inits;
  for (const auto& t : g.initializer()) inits.insert(t.name());
  for (const auto& [name, t] : model->state_dict()) {
    if (name.find("num_batches_tracked") != std::string::npos) EXPECT_FALSE(inits.count(name)) << name;
    else EXPECT_TRUE(inits.count(name)) << name << " missing";
  }
  // Eval graph: no dropout, one BatchNormalization per BN layer (bn1..bn5, bni1..bni5).
  EXPECT_EQ(s.op_types.count("Dropout"), 0u);
  EXPECT_EQ(s.op_types.at("BatchNormalization"), 10);
  EXPECT_EQ(s.op_types.at("Sigmoid"), 1);
  EXPECT_EQ(s.op_types.at("Tanh"), 2);
  EXPECT_EQ(s.op_types.at("ConvTranspose"), 3);
  EXPECT_EQ(s.op_types.at("MaxPool"), 5);
  EXPECT_EQ(s.op_types.at("Concat"), 5);
  int64_t params = 0;
  for (const auto& [name, t] : model->named_parameters()) params += t.numel();
  EXPECT_EQ(params, 592300);
  EXPECT_GE(s.initializer_values, params);
}

TEST(OnnxExport, ExportLeavesTheModelsModeAndGradientsAlone) {
  auto model = make_model(cfg("ginnet", 4));
  model->train();
  export_onnx(*model, OnnxExportOptions{});
  EXPECT_TRUE(model->is_training());
  for (const auto& [name, t] : model->named_parameters()) EXPECT_FALSE(t.grad().defined()) << name;
}

TEST(OnnxExport, OpenCvDnnMatchesOurForwardOnTheAuthorsCheckpoints) {
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  GRASP_SHARED_FILE(grconv, "weights/grconvnet3_ch16_epoch30.safetensors");
  const auto xs = golden_inputs(ipath);
  for (const auto& path : {ginnet, grconv}) {
    auto model = load_model(path);
    const OnnxExportSummary s = export_onnx(*model, OnnxExportOptions{});
    for (size_t i = 0; i < xs.size(); ++i) expect_parity(*model, s, xs[i], path.filename().string() + " image " + std::to_string(i));
  }
}

TEST(OnnxExport, DynamicBatchRunsSeveralImagesAtOnce) {
  GRASP_SHARED_FILE(ipath, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(ginnet, "weights/ginnet_authors_epoch06.safetensors");
  const auto xs = golden_inputs(ipath);
  auto model = load_model(ginnet);
  OnnxExportOptions o;
  o.dynamic_batch = true;
  const OnnxExportSummary s = export_onnx(*model, o);
  const onnx::ModelProto m = parse(s);
  EXPECT_EQ(m.graph().input(0).type().tensor_type().shape().dim(0).dim_param(), "N");
  EXPECT_EQ(m.graph().output(2).type().tensor_type().shape().dim(0).dim_param(), "N");
  const ag::Tensor batch = ag::concat({xs[0], xs[1], xs[0]}, 0);  // [3, 4, 224, 224]
  expect_parity(*model, s, batch, "batch of 3");
}

TEST(OnnxExport, GRConvNetAndGGCNNExportAtOtherOpsetsAndSizes) {
  for (const auto& [arch, in, cs] : {std::tuple{"grconvnet", 1, 32}, std::tuple{"ggcnn", 1, 32}}) {
    auto model = make_model(cfg(arch, in, cs));
    OnnxExportOptions o;
    o.opset = 17;
    o.height = o.width = 96;
    const OnnxExportSummary s = export_onnx(*model, o);
    EXPECT_EQ(parse(s).opset_import(0).version(), 17) << arch;
    std::mt19937_64 gen(7);
    expect_parity(*model, s, ag::Tensor::randn({1, in, 96, 96}, gen), arch);
  }
}

TEST(OnnxExport, RGINNetExportsTheNearestCodeStepAsOnnxOps) {
  const auto vq = std::filesystem::path(GRASP_SOURCE_DIR) / "models/vqvae_cornell75.safetensors";
  ASSERT_TRUE(std::filesystem::exists(vq)) << vq;
  ModelConfig c = cfg("rginnet", 3);
  c.vqvae_checkpoint = vq.string();
  c.vqvae = read_vqvae_config(read_safetensors(vq));
  auto model = make_model(c);
  const OnnxExportSummary s = export_onnx(*model, OnnxExportOptions{});
  EXPECT_EQ(s.op_types.at("ArgMin"), 1);
  EXPECT_EQ(s.op_types.at("Gather"), 1);
  // The frozen VQ-VAE's weights are initializers under their state-dict names too.
  std::set<std::string> inits;
  const onnx::ModelProto m = parse(s);
  for (const auto& t : m.graph().initializer()) inits.insert(t.name());
  for (const auto& [name, t] : model->named_buffers())
    if (name.find("_embedding.weight") != std::string::npos) EXPECT_TRUE(inits.count(name)) << name;
  // (Parity: OnnxRuntime.RGINNetMatchesOurForward; OpenCV DNN 4.6 imports Gather only with constant indices.)
}

TEST(OnnxExport, BadRequestsAreRefusedWithOneLine) {
  auto ggcnn = make_model(cfg("ggcnn", 1));
  OnnxExportOptions o;
  o.dynamic_batch = true;
  // GG-CNN pads its input with a zeros block of the batch's size: not expressible for any N.
  const std::string e = grasp::testing::error_of([&] { export_onnx(*ggcnn, o); });
  EXPECT_NE(e.find("--dynamic-batch"), std::string::npos) << e;
  EXPECT_NE(e.find("fixed batch"), std::string::npos) << e;
  OnnxExportOptions bad;
  bad.opset = 12;
  EXPECT_NE(grasp::testing::error_of([&] { export_onnx(*ggcnn, bad); }).find("13..17"), std::string::npos);
}
