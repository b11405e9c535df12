// What a checkpoint says about itself (`grasp info --checkpoint`): its source, training progress, the
// run's config (hash and key facts), its split, and the input the model expects.
#pragma once
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace grasp::eval {

// Where the split shown comes from: the run's split.txt (or a released model's NAME_split.txt beside
// NAME.safetensors), only the config's spec, or nowhere.
enum class SplitSource { kUnknown, kSplitFile, kConfig };
// Who made the file: grasp train, grasp import-torch, or something without our metadata.
enum class CheckpointSource { kTrained, kImported, kForeign };
const char* to_string(SplitSource s);       // "", "split.txt", "config" (the JSON's words)
const char* to_string(CheckpointSource s);  // "trained", "imported", "foreign"

struct SplitInfo {
  SplitSource from = SplitSource::kUnknown;
  std::filesystem::path file;  // the split file read, when from == kSplitFile
  std::string spec;          // data.split of the config ("" when unknown)
  std::string labels;        // data.labels of the config
  // Counted from split.txt (train is what the model trained on: validation images are not in it).
  std::optional<size_t> train, test, labelled, validation;  // validation: from val_ids.txt beside
};

struct CheckpointInfo {
  std::filesystem::path file;
  CheckpointSource source = CheckpointSource::kForeign;
  std::string source_text;  // one line for the table, e.g. "trained here by grasp 0.1.0"
  std::string grasp_version;  // the grasp that wrote it, "" when not recorded
  std::string imported_from;  // the PyTorch file grasp import-torch read
  std::optional<int64_t> epoch, step, batch;  // completed epochs, optimizer steps, batches into the next epoch
  std::string config_hash;  // 16 hex digits: FNV-1a 64 of the config text stored in the file; "" without one
  std::string data_root, dataset, output_size;  // from the stored config, as written there ("" when absent)
  std::string arch;         // the model's architecture (metadata, else guessed from the tensors)
  int input_channels = 0;
  SplitInfo split;
  std::vector<std::string> channel_order;  // e.g. {"depth", "R", "G", "B"}
  std::string normalisation;
};

// Reads `file`'s metadata (a safetensors or PyTorch file) and the run files beside it (run/split.txt,
// run/val_ids.txt for run/checkpoints/NAME.safetensors; NAME_split.txt beside a released NAME.safetensors). `arch` and `input_channels` are those of the
// model built from the file (nn::model_info): a foreign file has no metadata to say them.
CheckpointInfo checkpoint_info(const std::filesystem::path& file, const std::string& arch, int input_channels);

// The metadata block `grasp info` prints before the layer table.
std::string format_checkpoint_info(const CheckpointInfo& info);
// {"file", "source", "source_text", "grasp_version", "imported_from", "epoch", "step", "batch", "config_hash",
//  "config": {"data.root", "data.dataset", "data.split", "data.labels", "data.output_size"},
//  "model": {"arch", "input_channels", "guessed"}, "split": {"from", "file", "train", "test", "labelled", "validation"},
//  "input": {"channels", "order", "normalisation"}}; unknown values are null.
nlohmann::json checkpoint_info_json(const CheckpointInfo& info);

}  // namespace grasp::eval
