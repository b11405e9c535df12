// The authors' released PyTorch files, read without Python: bit-identical to the converted safetensors, and loadable directly.
#include <gtest/gtest.h>

#include "common/safetensors.h"
#include "torch/torch_file.h"
#include "nn/checkpoint.h"
#include "support/shared.h"

namespace {

using namespace grasp;

struct Released {
  const char* original;
  const char* converted;
  const char* container;
  const char* root;
  size_t tensors;
  int64_t parameters;  // WEIGHTS.md
  const char* arch;
  int channel_size;
};
const Released kReleased[] = {
    {"weights/original/ginnet_epoch_06_iou_0.99", "weights/ginnet_authors_epoch06.safetensors", "zip archive",
     "inference.models.GINNet.GenerativeInceptionNN", 130, 592'300, "ginnet", 32},
    {"weights/original/grconvnet3_ch16_epoch_30_iou_0.97", "weights/grconvnet3_ch16_epoch30.safetensors", "legacy stream",
     "inference.models.grconvnet3.GenerativeResnet", 115, 479'156, "grconvnet", 16},
};

}  // namespace

// Every tensor: the same name, dtype, shape and bytes as the file PyTorch 1.13 converted.
TEST(ImportTorch, ReleasedFilesConvertBitIdenticalToTheSharedSafetensors) {
  for (const Released& r : kReleased) {
    GRASP_SHARED_FILE(original, r.original);
    GRASP_SHARED_FILE(converted, r.converted);
    const TorchFile t = read_torch_file(original);
    const SafeTensorsFile ref = read_safetensors(converted);
    EXPECT_EQ(t.container, r.container);
    EXPECT_EQ(t.root, r.root);
    ASSERT_EQ(t.tensors.size(), r.tensors) << original;
    ASSERT_EQ(ref.tensors.size(), r.tensors) << converted;
    int64_t parameters = 0;
    for (const auto& [name, want] : ref.tensors) {
      ASSERT_TRUE(t.tensors.count(name)) << original << " lacks " << name;
      const StoredTensor& got = t.tensors.at(name);
      EXPECT_EQ(got.dtype, want.dtype) << name;
      EXPECT_EQ(got.shape, want.shape) << name;
      EXPECT_TRUE(got.bytes == want.bytes) << name << ": the bytes differ";
      if (t.parameters.count(name)) parameters += got.numel();
    }
    EXPECT_EQ(parameters, r.parameters) << original;
  }
}

// nn::load_model takes the PyTorch file as it takes the safetensors: the same model, the same weights.
TEST(ImportTorch, LoadModelReadsThePyTorchFileDirectly) {
  for (const Released& r : kReleased) {
    GRASP_SHARED_FILE(original, r.original);
    GRASP_SHARED_FILE(converted, r.converted);
    const auto a = nn::load_model(original);
    const auto b = nn::load_model(converted);
    EXPECT_EQ(a->config.arch, r.arch);
    EXPECT_EQ(a->config.channel_size, r.channel_size);
    EXPECT_EQ(a->config.input_channels, 4);
    EXPECT_EQ(a->num_parameters(), r.parameters);
    const auto sa = a->state_dict(), sb = b->state_dict();
    ASSERT_EQ(sa.size(), sb.size());
    for (size_t i = 0; i < sa.size(); ++i) {
      ASSERT_EQ(sa[i].first, sb[i].first);
      ASSERT_EQ(sa[i].second.numel(), sb[i].second.numel());
      for (int64_t k = 0; k < sa[i].second.numel(); ++k)
        ASSERT_EQ(sa[i].second.data()[k], sb[i].second.data()[k]) << sa[i].first << "[" << k << "]";
    }
    // read_tensor_file: the PyTorch file as a SafeTensorsFile (names the class), a safetensors file as it is.
    const SafeTensorsFile via = read_tensor_file(original);
    EXPECT_EQ(via.tensors.size(), r.tensors);
    EXPECT_EQ(via.metadata.at("class"), std::string(r.root).substr(std::string(r.root).rfind('.') + 1));
    EXPECT_EQ(read_tensor_file(converted).metadata, read_safetensors(converted).metadata);
  }
}
