// Checkpoint metadata for `grasp info`: read from the file and the run files beside it, never guessed silently.
#include "eval/checkpoint_info.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "common/check.h"
#include "common/safetensors.h"
#include "torch/torch_file.h"
#include "data/sample.h"
#include "data/synth_random.h"
#include "eval/eval_run.h"
#include "nn/checkpoint.h"

namespace grasp::eval {

namespace fs = std::filesystem;

namespace {

bool starts_like_torch(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[64] = {};
  in.read(head, sizeof head);
  return looks_like_torch_file(reinterpret_cast<const uint8_t*>(head), static_cast<size_t>(in.gcount()));
}

// Lines of `file` that start with `tag` + " ", counted per tag; empty when the file is absent.
std::map<std::string, size_t> count_tagged_lines(const fs::path& file) {
  std::map<std::string, size_t> n;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const size_t space = line.find(' ');
    ++n[space == std::string::npos ? "" : line.substr(0, space)];
  }
  return n;
}

size_t count_id_lines(const fs::path& file) {
  size_t n = 0;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

// config[section][key] as text; "" when absent or not a scalar.
std::string config_value(const YAML::Node& config, const char* section, const char* key) {
  if (!config.IsMap() || !config[section] || !config[section].IsMap()) return "";
  const YAML::Node v = config[section][key];
  return v && v.IsScalar() ? v.Scalar() : "";
}

std::string hex64(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// The run folder of run/checkpoints/NAME.safetensors; the file's own folder otherwise.
fs::path run_dir_of(const fs::path& file) {
  const fs::path dir = file.parent_path();
  return dir.filename() == "checkpoints" ? dir.parent_path() : dir;
}

}  // namespace

const char* to_string(SplitSource s) {
  switch (s) {
    case SplitSource::kSplitFile: return "split.txt";
    case SplitSource::kConfig: return "config";
    case SplitSource::kUnknown: break;
  }
  return "";
}

const char* to_string(CheckpointSource s) {
  switch (s) {
    case CheckpointSource::kTrained: return "trained";
    case CheckpointSource::kImported: return "imported";
    case CheckpointSource::kForeign: break;
  }
  return "foreign";
}

CheckpointInfo checkpoint_info(const fs::path& file, const std::string& arch, int input_channels) {
  CheckpointInfo info;
  info.file = file;
  info.arch = arch;
  info.input_channels = input_channels;
  const SafeTensorsFile tensors = read_tensor_file(file);
  const std::optional<nn::CheckpointMeta> meta = nn::read_checkpoint_meta(tensors);
  if (!meta) {
    info.source = CheckpointSource::kForeign;
    info.source_text = str_cat("imported/foreign: ", starts_like_torch(file) ? "a PyTorch file" : "a safetensors file",
                               " without ginnet.cpp metadata (architecture and input channels guessed from the tensor "
                               "names and shapes; no training record)");
  } else {
    nlohmann::json extra = nlohmann::json::parse(meta->extra_json, nullptr, false);
    if (!extra.is_object()) extra = nlohmann::json::object();
    info.grasp_version = meta->grasp_version;
    const std::string by = info.grasp_version.empty() ? "(grasp version not recorded)" : "by grasp " + info.grasp_version;
    if (extra.contains("imported_from")) {
      info.source = CheckpointSource::kImported;
      info.imported_from = extra.value("imported_from", "");
      info.source_text = str_cat("imported from the PyTorch file ", info.imported_from, " by grasp import-torch ",
                                 info.grasp_version.empty() ? "(version not recorded)" : info.grasp_version,
                                 "; not trained here");
    } else {
      info.source = CheckpointSource::kTrained;
      info.source_text = "trained here " + by;
      info.epoch = meta->epoch;
      info.step = meta->step;
      if (extra.contains("batch") && extra["batch"].is_number_integer()) info.batch = extra["batch"].get<int64_t>();
    }
    if (!meta->config_yaml.empty()) {
      info.config_hash = hex64(data::stable_hash(meta->config_yaml.c_str()));
      YAML::Node config;
      try {
        config = YAML::Load(meta->config_yaml);
      } catch (const YAML::Exception&) {
        config = YAML::Node();  // an unreadable config: its hash is still shown, its facts are not
      }
      info.data_root = config_value(config, "data", "root");
      info.dataset = config_value(config, "data", "dataset");
      info.output_size = config_value(config, "data", "output_size");
      info.split.spec = config_value(config, "data", "split");
      info.split.labels = config_value(config, "data", "labels");
      if (!info.split.spec.empty()) info.split.from = SplitSource::kConfig;
    }
  }
  // The run's split.txt (run/checkpoints/NAME.safetensors), else a released model's NAME_split.txt beside it.
  const fs::path run = run_dir_of(file);
  const fs::path released = file.parent_path() / (file.stem().string() + "_split.txt");
  const fs::path split_file = fs::is_regular_file(run / "split.txt") ? run / "split.txt" : released;
  if (info.source == CheckpointSource::kTrained && fs::is_regular_file(split_file)) {
    info.split.from = SplitSource::kSplitFile;
    info.split.file = split_file;
    auto n = count_tagged_lines(split_file);
    info.split.train = n["train"];
    info.split.test = n["test"];
    if (n.count("labelled")) info.split.labelled = n["labelled"];
    if (split_file == run / "split.txt" && fs::is_regular_file(run / "val_ids.txt"))
      info.split.validation = count_id_lines(run / "val_ids.txt");
  }
  data::InputChannels channels = data::InputChannels::kRgb;  // a VQ-VAE reads RGB
  try {
    if (arch != "vqvae") {
      nn::ModelConfig c;
      c.arch = arch;
      c.input_channels = input_channels;
      channels = input_channels_for(c);
    }
    info.channel_order = data::channel_names(channels);
    info.normalisation = data::input_normalisation(channels);
  } catch (const Error&) {
    info.normalisation = str_cat("unknown: ", input_channels, " input channels are none of 1 (depth), 3 (RGB), 4 (RGB-D)");
  }
  return info;
}

std::string format_checkpoint_info(const CheckpointInfo& c) {
  std::ostringstream os;
  auto or_unknown = [](const std::string& s) { return s.empty() ? std::string("?") : s; };
  os << "checkpoint: " << c.file.string() << "\n";
  os << "  source: " << c.source_text << "\n";
  if (c.epoch) {
    os << "  epoch: " << *c.epoch << " completed";
    if (c.batch && *c.batch > 0) os << " + " << *c.batch << " batches of epoch " << *c.epoch + 1 << " (interrupted)";
    os << ", step: " << *c.step << "\n";
  }
  if (c.config_hash.empty()) {
    os << "  config: none recorded\n";
  } else {
    os << "  config: hash " << c.config_hash << " (FNV-1a 64 of the config text stored in the checkpoint)\n";
    os << "  data: root " << or_unknown(c.data_root) << " (" << or_unknown(c.dataset) << "), split "
       << or_unknown(c.split.spec) << ", labels " << or_unknown(c.split.labels) << "\n";
  }
  os << "  model: " << c.arch << ", " << c.input_channels << " input channels" << (c.source == CheckpointSource::kForeign ? " (guessed)" : "")
     << "\n";
  os << "  split: ";
  if (c.split.from == SplitSource::kSplitFile) {
    os << *c.split.train << " train";
    if (c.split.validation) os << " + " << *c.split.validation << " validation";
    os << ", " << *c.split.test << " test";
    if (c.split.labelled) os << ", " << *c.split.labelled << " labelled";
    os << " (" << c.split.file.string() << (c.split.validation ? ", val_ids.txt" : "") << ")\n";
  } else if (c.split.from == SplitSource::kConfig) {
    os << "data.split " << c.split.spec << ", data.labels " << or_unknown(c.split.labels) << " (no split.txt beside the "
       << "checkpoint; its ids: grasp data-info --data DATA_ROOT --split " << c.split.spec << " --list)\n";
  } else {
    os << "unknown (no split recorded)\n";
  }
  os << "  input: ";
  if (c.channel_order.empty()) {
    os << c.normalisation << "\n";
  } else {
    for (size_t i = 0; i < c.channel_order.size(); ++i) os << (i ? ", " : "") << c.channel_order[i];
    if (!c.output_size.empty()) os << " (" << c.output_size << " x " << c.output_size << ", data.output_size)";
    os << "; " << c.normalisation << "\n";
  }
  return os.str();
}

nlohmann::json checkpoint_info_json(const CheckpointInfo& c) {
  auto text = [](const std::string& s) { return s.empty() ? nlohmann::json() : nlohmann::json(s); };
  auto number = [](const auto& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  nlohmann::json j;
  j["file"] = c.file.string();
  j["source"] = to_string(c.source);
  j["source_text"] = c.source_text;
  j["grasp_version"] = text(c.grasp_version);
  j["imported_from"] = text(c.imported_from);
  j["epoch"] = number(c.epoch);
  j["step"] = number(c.step);
  j["batch"] = number(c.batch);
  j["config_hash"] = text(c.config_hash);
  j["config"] = {{"data.root", text(c.data_root)},   {"data.dataset", text(c.dataset)},
                 {"data.split", text(c.split.spec)}, {"data.labels", text(c.split.labels)},
                 {"data.output_size", text(c.output_size)}};
  j["model"] = {{"arch", c.arch}, {"input_channels", c.input_channels}, {"guessed", c.source == CheckpointSource::kForeign}};
  j["split"] = {{"from", text(to_string(c.split.from))},
                {"file", c.split.file.empty() ? nlohmann::json() : nlohmann::json(c.split.file.string())},
                {"train", number(c.split.train)},
                {"test", number(c.split.test)},
                {"labelled", number(c.split.labelled)},
                {"validation", number(c.split.validation)}};
  j["input"] = {{"channels", c.input_channels}, {"order", c.channel_order}, {"normalisation", c.normalisation}};
  return j;
}

}  // namespace grasp::eval
