// "Did you mean": edit distance, the closest name, the closest existing path.
#include "common/suggest.h"

#include <gtest/gtest.h>

#include <fstream>

#include "support/scratch.h"

namespace grasp {
namespace {

TEST(Suggest, EditDistanceCountsInsertionsDeletionsSubstitutionsAndSwaps) {
  EXPECT_EQ(edit_distance("train", "train"), 0);
  EXPECT_EQ(edit_distance("trian", "train"), 1);  // a swap of neighbours is one edit
  EXPECT_EQ(edit_distance("epoch", "epochs"), 1);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(edit_distance("", "abc"), 3);
  EXPECT_EQ(edit_distance("Train", "train"), 0);  // case-insensitive
}

TEST(Suggest, ClosestNameOnlyForLikelyTypos) {
  const std::vector<std::string> keys = {"epochs", "batch_size", "seed", "threads"};
  EXPECT_EQ(closest_name("epoch", keys), "epochs");
  EXPECT_EQ(closest_name("batchsize", keys), "batch_size");
  EXPECT_EQ(closest_name("sed", keys), "seed");
  EXPECT_EQ(closest_name("learning_rate", keys), "");  // nothing close: no guess
  EXPECT_EQ(closest_name("x", keys), "");
  EXPECT_EQ(did_you_mean("thread", keys), " (did you mean 'threads'?)");
  EXPECT_EQ(did_you_mean("zzz", keys), "");
}

TEST(Suggest, ClosestPathFixesTheFileAndTheFolderName) {
  testing::Scratch s("suggest_path");
  std::filesystem::create_directories(s / "models");
  std::ofstream(s / "models" / "ginnet_cornell75.safetensors") << "x";
  const std::string file = did_you_mean_path(s / "models" / "ginnet_cornel75.safetensors");
  EXPECT_EQ(file, " (did you mean '" + (s / "models" / "ginnet_cornell75.safetensors").string() + "'?)");
  const std::string folder = did_you_mean_path(s / "model" / "ginnet_cornell75.safetensors");
  EXPECT_EQ(folder, " (did you mean '" + (s / "models" / "ginnet_cornell75.safetensors").string() + "'?)");
  EXPECT_EQ(did_you_mean_path(s / "models" / "resnet.onnx"), "");                      // nothing close
  EXPECT_EQ(did_you_mean_path(s / "models" / "ginnet_cornell75.safetensors"), "");      // it exists
}

}  // namespace
}  // namespace grasp
