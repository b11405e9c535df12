// YAML <-> TrainConfig with strict key checking and file/line/key error messages.
#include "train/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "common/check.h"

namespace grasp::train {

namespace {

// Reads one YAML section, remembering which keys were used so the rest can be reported.
class Section {
 public:
  Section(const YAML::Node& node, std::string name, const std::string& source)
      : node_(node), name_(std::move(name)), source_(source) {
    GRASP_CHECK(!node_ || node_.IsNull() || node_.IsMap(), where(node_), "'", name_, "' must be a mapping");
  }

  template <typename T>
  void get(const char* key, T& out) {
    used_.insert(key);
    if (!node_ || node_.IsNull() || !node_[key]) return;
    const YAML::Node v = node_[key];
    try {
      out = v.as<T>();
    } catch (const YAML::Exception&) {
      GRASP_FAIL(where(v), "key '", name_, ".", key, "': expected ", type_name<T>(), ", got '", scalar(v), "'");
    }
  }

  YAML::Node raw(const char* key) {
    used_.insert(key);
    return node_ && node_.IsMap() ? node_[key] : YAML::Node();
  }

  void finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      GRASP_CHECK(used_.count(k), where(kv.first), "unknown key '", name_, ".", k, "' (known: ", known(), ")");
    }
  }

  std::string where(const YAML::Node& n) const {
    const auto m = n.Mark();
    return m.line >= 0 ? str_cat(source_, ":", m.line + 1, ": ") : source_ + ": ";
  }

 private:
  template <typename T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>) return "true or false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else return "a string";
  }
  static std::string scalar(const YAML::Node& v) { return v.IsScalar() ? v.Scalar() : "<a list or mapping>"; }
  std::string known() const {
    std::string s;
    for (const auto& k : used_) s += (s.empty() ? "" : ", ") + k;
    return s;
  }

  YAML::Node node_;
  std::string name_;
  const std::string& source_;
  std::set<std::string> used_;
};

void apply_override(YAML::Node root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  GRASP_CHECK(eq != std::string::npos && eq > 0, "--set '", assignment, "': expected key=value (e.g. train.epochs=1)");
  const std::string key = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  GRASP_CHECK(parts.size() == 2, "--set '", assignment, "': expected a section.key name such as train.epochs");
  YAML::Node section = root[parts[0]];
  if (!section || section.IsNull()) {
    root[parts[0]] = YAML::Node(YAML::NodeType::Map);
    section = root[parts[0]];
  }
  section[parts[1]] = YAML::Load(value);
}

void check(bool ok, const TrainConfig& c, const std::string& key, const std::string& expected) {
  GRASP_CHECK(ok, c.source, ": key '", key, "': expected ", expected);
}

void validate(const TrainConfig& c) {
  check(c.model.input_channels == 1 || c.model.input_channels == 3 || c.model.input_channels == 4, c,
        "model.input_channels", "1 (depth), 3 (RGB) or 4 (RGB-D)");
  check(c.model.channel_size > 0, c, "model.channel_size", "a positive integer");
  check(c.model.dropout_prob >= 0 && c.model.dropout_prob < 1, c, "model.dropout_prob", "a value in [0, 1)");
  check(!c.data.root.empty(), c, "data.root", "the dataset folder");
  check(c.data.dataset == "cornell" || c.data.dataset == "jacquard" || c.data.dataset == "synthetic", c, "data.dataset",
        "cornell, jacquard or synthetic");
  check(c.data.val_fraction >= 0 && c.data.val_fraction < 1, c, "data.val_fraction", "a value in [0, 1)");
  check(c.data.jacquard_depth == "perfect" || c.data.jacquard_depth == "stereo", c, "data.jacquard_depth",
        "perfect or stereo");
  check(c.data.output_size >= 32, c, "data.output_size", "at least 32");
  check(c.train.epochs >= 1, c, "train.epochs", "at least 1");
  check(c.train.batch_size >= 1, c, "train.batch_size", "at least 1");
  check(c.train.steps_per_epoch >= 0, c, "train.steps_per_epoch", "0 (one pass) or a positive count");
  check(c.train.early_stopping_patience >= 0, c, "train.early_stopping_patience", ">= 0");
  check(c.train.select_on == "val" || c.train.select_on == "test", c, "train.select_on", "val or test");
  check(c.train.select_metric == "accuracy" || c.train.select_metric == "loss", c, "train.select_metric",
        "accuracy or loss");
  check(c.train.val_every >= 1, c, "train.val_every", "at least 1");
  check(c.optim.name == "adam" || c.optim.name == "sgd", c, "optim.name", "adam or sgd");
  check(c.optim.lr > 0 && std::isfinite(c.optim.lr), c, "optim.lr", "a positive number");
  check(c.schedule.name == "constant" || c.schedule.name == "step" || c.schedule.name == "cosine", c, "schedule.name",
        "constant, step or cosine");
  check(c.schedule.step_epochs >= 1, c, "schedule.step_epochs", "at least 1");
  check(c.data.target_quality == "box" || c.data.target_quality == "gaussian", c, "data.target_quality",
        "box or gaussian");
  check(c.data.target_width_scale >= 0 && std::isfinite(c.data.target_width_scale), c, "data.target_width_scale",
        "0 (output_size / 2, the reference) or a positive number of pixels");
  check(c.loss.kind == "smooth_l1" || c.loss.kind == "mse", c, "loss.kind", "smooth_l1 or mse");
  check(c.loss.beta > 0 && std::isfinite(c.loss.beta), c, "loss.beta", "a positive number");
  check(c.loss.grasp_pixel_weight > 0 && std::isfinite(c.loss.grasp_pixel_weight), c, "loss.grasp_pixel_weight",
        "a positive number (1 = the reference)");
  check(c.eval.iou_threshold > 0 && c.eval.iou_threshold < 1, c, "eval.iou_threshold", "a value in (0, 1)");
  check(c.eval.top_k >= 1, c, "eval.top_k", "at least 1");
  c.augment.validate();
}

}  // namespace

TrainConfig parse_config(const std::string& text, const std::string& source, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    GRASP_FAIL(source, ":", e.mark.line + 1, ": invalid YAML: ", e.msg);
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  GRASP_CHECK(root.IsMap(), source, ": expected a mapping of sections (model, data, train, ...)");
  for (const auto& o : overrides) apply_override(root, o);
  TrainConfig c;
  c.source = source;
  const std::set<std::string> sections = {"model", "data", "augment", "train", "optim", "schedule", "loss", "eval"};
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    GRASP_CHECK(sections.count(k), source, ":", kv.first.Mark().line + 1, ": unknown section '", k,
                "' (known: model, data, augment, train, optim, schedule, loss, eval)");
  }
  {
    Section s(root["model"], "model", source);
    s.get("arch", c.model.arch);
    s.get("input_channels", c.model.input_channels);
    s.get("channel_size", c.model.channel_size);
    s.get("dropout", c.model.dropout);
    s.get("dropout_prob", c.model.dropout_prob);
    s.finish();
  }
  {
    Section s(root["data"], "data", source);
    s.get("root", c.data.root);
    s.get("dataset", c.data.dataset);
    s.get("split", c.data.split);
    s.get("labels", c.data.labels);
    s.get("val_fraction", c.data.val_fraction);
    s.get("val_seed", c.data.val_seed);
    s.get("jacquard_depth", c.data.jacquard_depth);
    s.get("output_size", c.data.output_size);
    s.get("target_quality", c.data.target_quality);
    s.get("target_width_scale", c.data.target_width_scale);
    s.finish();
  }
  if (root["augment"]) {
    try {
      c.augment = data::augment_options_from_yaml(root["augment"]);
    } catch (const Error& e) {
      GRASP_FAIL(source, ":", root["augment"].Mark().line + 1, ": augment: ", e.what());
    }
  }
  {
    Section s(root["train"], "train", source);
    s.get("epochs", c.train.epochs);
    s.get("batch_size", c.train.batch_size);
    s.get("steps_per_epoch", c.train.steps_per_epoch);
    s.get("seed", c.train.seed);
    s.get("early_stopping_patience", c.train.early_stopping_patience);
    s.get("select_on", c.train.select_on);
    s.get("select_metric", c.train.select_metric);
    s.get("val_every", c.train.val_every);
    s.get("max_val_images", c.train.max_val_images);
    s.get("threads", c.train.threads);
    s.finish();
  }
  {
    Section s(root["optim"], "optim", source);
    s.get("name", c.optim.name);
    s.get("lr", c.optim.lr);
    s.get("beta1", c.optim.beta1);
    s.get("beta2", c.optim.beta2);
    s.get("eps", c.optim.eps);
    s.get("momentum", c.optim.momentum);
    s.get("weight_decay", c.optim.weight_decay);
    s.finish();
  }
  {
    Section s(root["schedule"], "schedule", source);
    s.get("name", c.schedule.name);
    s.get("step_epochs", c.schedule.step_epochs);
    s.get("gamma", c.schedule.gamma);
    s.get("min_lr", c.schedule.min_lr);
    s.get("warmup_epochs", c.schedule.warmup_epochs);
    s.finish();
  }
  {
    Section s(root["loss"], "loss", source);
    s.get("kind", c.loss.kind);
    s.get("beta", c.loss.beta);
    s.get("grasp_pixel_weight", c.loss.grasp_pixel_weight);
    s.get("angle_width_on_grasps", c.loss.angle_width_on_grasps);
    s.finish();
  }
  {
    Section s(root["eval"], "eval", source);
    s.get("iou_threshold", c.eval.iou_threshold);
    s.get("top_k", c.eval.top_k);
    s.finish();
  }
  validate(c);
  return c;
}

TrainConfig load_config(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  GRASP_CHECK(in.good(), path.string(), ": cannot open configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path.string(), overrides);
}

std::string to_yaml(const TrainConfig& c) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "model" << YAML::Value << YAML::BeginMap << YAML::Key << "arch" << YAML::Value << c.model.arch
    << YAML::Key << "input_channels" << YAML::Value << c.model.input_channels << YAML::Key << "channel_size"
    << YAML::Value << c.model.channel_size << YAML::Key << "dropout" << YAML::Value << c.model.dropout << YAML::Key
    << "dropout_prob" << YAML::Value << c.model.dropout_prob << YAML::EndMap;
  e << YAML::Key << "data" << YAML::Value << YAML::BeginMap << YAML::Key << "root" << YAML::Value << c.data.root
    << YAML::Key << "dataset" << YAML::Value << c.data.dataset << YAML::Key << "split" << YAML::Value << c.data.split
    << YAML::Key << "labels" << YAML::Value << c.data.labels << YAML::Key << "val_fraction" << YAML::Value
    << c.data.val_fraction << YAML::Key << "val_seed" << YAML::Value << c.data.val_seed << YAML::Key
    << "jacquard_depth" << YAML::Value << c.data.jacquard_depth << YAML::Key << "output_size" << YAML::Value
    << c.data.output_size << YAML::Key << "target_quality" << YAML::Value << c.data.target_quality << YAML::Key
    << "target_width_scale" << YAML::Value << c.data.target_width_scale << YAML::EndMap;
  const auto& a = c.augment;
  e << YAML::Key << "augment" << YAML::Value << YAML::BeginMap << YAML::Key << "rotate90" << YAML::Value << a.rotate90
    << YAML::Key << "zoom_min" << YAML::Value << a.zoom_min << YAML::Key << "zoom_max" << YAML::Value << a.zoom_max
    << YAML::Key << "rotate_deg" << YAML::Value << a.rotate_deg << YAML::Key << "translate_px" << YAML::Value
    << a.translate_px << YAML::Key << "flip" << YAML::Value << a.flip << YAML::Key << "brightness" << YAML::Value
    << a.brightness << YAML::Key << "contrast" << YAML::Value << a.contrast << YAML::EndMap;
  const auto& t = c.train;
  e << YAML::Key << "train" << YAML::Value << YAML::BeginMap << YAML::Key << "epochs" << YAML::Value << t.epochs
    << YAML::Key << "batch_size" << YAML::Value << t.batch_size << YAML::Key << "steps_per_epoch" << YAML::Value
    << t.steps_per_epoch << YAML::Key << "seed" << YAML::Value << t.seed << YAML::Key << "early_stopping_patience"
    << YAML::Value << t.early_stopping_patience << YAML::Key << "select_on" << YAML::Value << t.select_on
    << YAML::Key << "select_metric" << YAML::Value << t.select_metric << YAML::Key
    << "val_every" << YAML::Value << t.val_every << YAML::Key << "max_val_images" << YAML::Value << t.max_val_images
    << YAML::Key << "threads" << YAML::Value << t.threads << YAML::EndMap;
  const auto& o = c.optim;
  e << YAML::Key << "optim" << YAML::Value << YAML::BeginMap << YAML::Key << "name" << YAML::Value << o.name
    << YAML::Key << "lr" << YAML::Value << o.lr << YAML::Key << "beta1" << YAML::Value << o.beta1 << YAML::Key
    << "beta2" << YAML::Value << o.beta2 << YAML::Key << "eps" << YAML::Value << o.eps << YAML::Key << "momentum"
    << YAML::Value << o.momentum << YAML::Key << "weight_decay" << YAML::Value << o.weight_decay << YAML::EndMap;
  const auto& s = c.schedule;
  e << YAML::Key << "schedule" << YAML::Value << YAML::BeginMap << YAML::Key << "name" << YAML::Value << s.name
    << YAML::Key << "step_epochs" << YAML::Value << s.step_epochs << YAML::Key << "gamma" << YAML::Value << s.gamma
    << YAML::Key << "min_lr" << YAML::Value << s.min_lr << YAML::Key << "warmup_epochs" << YAML::Value
    << s.warmup_epochs << YAML::EndMap;
  e << YAML::Key << "loss" << YAML::Value << YAML::BeginMap << YAML::Key << "kind" << YAML::Value << c.loss.kind
    << YAML::Key << "beta" << YAML::Value << c.loss.beta << YAML::Key << "grasp_pixel_weight" << YAML::Value
    << c.loss.grasp_pixel_weight << YAML::Key << "angle_width_on_grasps" << YAML::Value << c.loss.angle_width_on_grasps
    << YAML::EndMap;
  e << YAML::Key << "eval" << YAML::Value << YAML::BeginMap << YAML::Key << "iou_threshold" << YAML::Value
    << c.eval.iou_threshold << YAML::Key << "top_k" << YAML::Value << c.eval.top_k << YAML::EndMap;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

float scheduled_lr(const ScheduleConfig& s, float lr, int epoch, int epochs) {
  float rate = lr;
  if (s.name == "step") {
    rate = lr * std::pow(s.gamma, static_cast<float>(epoch / s.step_epochs));
  } else if (s.name == "cosine") {
    const float t = epochs > 1 ? static_cast<float>(epoch) / static_cast<float>(epochs - 1) : 1.f;
    rate = s.min_lr + 0.5f * (lr - s.min_lr) * (1.f + std::cos(static_cast<float>(M_PI) * t));
  }
  if (s.warmup_epochs > 0 && epoch < s.warmup_epochs)
    rate *= static_cast<float>(epoch + 1) / static_cast<float>(s.warmup_epochs + 1);
  return rate;
}

}  // namespace grasp::train
