// YAML <-> TrainConfig with strict key checking and file/line/key error messages.
#include "train/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "common/check.h"
#include "common/paths.h"
#include "common/suggest.h"

namespace grasp::train {

namespace {

// The keys that --set gave (dotted name -> the whole "key=value"): their errors blame --set, and
// their relative paths are relative to the working directory, not to the file.
using Overrides = std::map<std::string, std::string>;

// Reads one YAML section, remembering which keys were used so the rest can be reported.
class Section {
 public:
  Section(const YAML::Node& node, std::string name, const std::string& source, const Overrides& overrides)
      : node_(node), name_(std::move(name)), source_(source), overrides_(overrides) {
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
      GRASP_FAIL(where(key), "key '", name_, ".", key, "': expected ", type_name<T>(), ", got '", scalar(v), "'");
    }
  }

  // A path key (common/paths.h: ${VAR} expanded, relative to `base`, or to the working directory
  // for a --set value). An empty value (`key:` or `--set key=`) is no path, not the file "null".
  void get_path(const char* key, std::string& out, const std::filesystem::path& base) {
    if (node_ && !node_.IsNull() && node_[key] && node_[key].IsNull()) {
      used_.insert(key);
      out.clear();
      return;
    }
    get(key, out);
    out = resolve(key, out, base);
  }
  void get_paths(const char* key, std::vector<std::string>& out, const std::filesystem::path& base) {
    get(key, out);
    for (auto& p : out) p = resolve(key, p, base);
  }
  // A split or label spec: the FILE of ids:FILE is a path like the others.
  void get_spec(const char* key, std::string& out, const std::filesystem::path& base) {
    get(key, out);
    if (out.rfind("ids:", 0) == 0 && out.size() > 4) out = "ids:" + resolve(key, out.substr(4), base);
  }

  // A string key whose value must be one of `names`, stored as its enum.
  template <typename E>
  void choose(const char* key, E& out, const std::vector<std::pair<std::string, E>>& names) {
    std::string text;
    for (const auto& [n, e] : names)
      if (e == out) text = n;
    get(key, text);
    for (const auto& [n, e] : names)
      if (n == text) {
        out = e;
        return;
      }
    std::string known;
    for (const auto& [n, e] : names) known += (known.empty() ? "" : ", ") + n;
    std::vector<std::string> candidates;
    for (const auto& [n, e] : names) candidates.push_back(n);
    GRASP_FAIL(where(key), "key '", name_, ".", key, "': expected one of ", known, ", got '", text, "'",
               did_you_mean(text, candidates));
  }

  void finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      GRASP_CHECK(kv.first.IsScalar(), where(kv.first), "'", name_, "': expected key names, got a list or mapping as a key");
      const std::string k = kv.first.as<std::string>();
      if (used_.count(k)) continue;
      const std::string match = closest_name(k, std::vector<std::string>(used_.begin(), used_.end()));
      const std::string hint = match.empty() ? "" : str_cat(" (did you mean '", name_, ".", match, "'?)");
      GRASP_FAIL(where(k, kv.first), "unknown key '", name_, ".", k, "'",
                 hint.empty() ? str_cat(" (known: ", known(), ")") : hint);
    }
  }

  std::string where(const YAML::Node& n) const {
    const auto m = n.Mark();
    return m.line >= 0 ? str_cat(source_, ":", m.line + 1, ": ") : source_ + ": ";
  }
  // Where key `key` was written: its --set option, or the file and line.
  std::string where(const std::string& key, const YAML::Node& n) const {
    const auto it = overrides_.find(name_ + "." + key);
    return it != overrides_.end() ? str_cat("--set '", it->second, "': ") : where(n);
  }
  std::string where(const std::string& key) const { return where(key, node_ ? node_[key] : YAML::Node()); }

 private:
  template <typename T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>) return "true or false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else if constexpr (std::is_same_v<T, std::vector<std::string>>) return "a list of strings";
    else return "a string";
  }
  std::string resolve(const char* key, const std::string& text, const std::filesystem::path& base) const {
    if (text.empty()) return text;
    const bool from_set = overrides_.count(name_ + "." + key) > 0;
    try {
      return resolve_config_path(text, from_set ? std::filesystem::path() : base).string();
    } catch (const Error& e) {
      GRASP_FAIL(where(key), "key '", name_, ".", key, "': ", e.what());
    }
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
  const Overrides& overrides_;
  std::set<std::string> used_;
};

// Every section and key of a config file in file order: the one list that parsing and to_yaml
// (the resolved config a resumed run reads back) share. C is TrainConfig or const TrainConfig.
struct Writer;

template <typename C, typename Visitor>
void visit_keys(C& c, Visitor& v) {
  v.section("model");
  v.key("arch", c.model.arch);
  v.key("input_channels", c.model.input_channels);
  v.key("channel_size", c.model.channel_size);
  v.key("dropout", c.model.dropout);
  v.key("dropout_prob", c.model.dropout_prob);
  v.path("vqvae_checkpoint", c.model.vqvae_checkpoint);
  v.key("decoder_init", c.model.decoder_init);
  v.path("init_checkpoint", c.init.checkpoint);
  v.key("init_reinit", c.init.reinit);
  v.key("init_freeze", c.init.freeze);
  v.section("data");
  v.path("root", c.data.root);
  v.key("dataset", c.data.dataset);
  v.spec("split", c.data.split);
  v.spec("labels", c.data.labels);
  v.key("val_fraction", c.data.val_fraction);
  v.key("val_seed", c.data.val_seed);
  v.key("jacquard_depth", c.data.jacquard_depth);
  v.key("min_valid_depth", c.data.min_valid_depth);
  v.key("output_size", c.data.output_size);
  v.key("target_quality", c.data.target_quality);
  v.key("target_width_scale", c.data.target_width_scale);
  v.key("unlabelled", c.data.unlabelled);
  v.key("unlabelled_include_test", c.data.unlabelled_include_test);
  v.paths("unlabelled_roots", c.data.unlabelled_roots);
  v.augment(c.augment);
  v.section("train");
  v.choice("objective", c.train.objective, objective_names());
  v.key("epochs", c.train.epochs);
  v.key("batch_size", c.train.batch_size);
  v.key("steps_per_epoch", c.train.steps_per_epoch);
  v.key("seed", c.train.seed);
  v.key("early_stopping_patience", c.train.early_stopping_patience);
  v.key("select_on", c.train.select_on);
  v.key("select_metric", c.train.select_metric);
  v.key("val_every", c.train.val_every);
  v.key("max_val_images", c.train.max_val_images);
  v.key("threads", c.train.threads);
  v.key("on_nonfinite", c.train.on_nonfinite);
  v.key("max_nonfinite_in_a_row", c.train.max_nonfinite_in_a_row);
  v.key("sync_batchnorm", c.train.sync_batchnorm);
  v.key("precision", c.train.precision);
  v.section("optim");
  v.key("name", c.optim.name);
  v.key("lr", c.optim.lr);
  v.key("beta1", c.optim.beta1);
  v.key("beta2", c.optim.beta2);
  v.key("eps", c.optim.eps);
  v.key("momentum", c.optim.momentum);
  v.key("weight_decay", c.optim.weight_decay);
  v.section("schedule");
  v.key("name", c.schedule.name);
  v.key("step_epochs", c.schedule.step_epochs);
  v.key("gamma", c.schedule.gamma);
  v.key("min_lr", c.schedule.min_lr);
  v.key("warmup_epochs", c.schedule.warmup_epochs);
  v.section("loss");
  v.key("kind", c.loss.kind);
  v.key("beta", c.loss.beta);
  v.key("grasp_pixel_weight", c.loss.grasp_pixel_weight);
  v.key("angle_width_on_grasps", c.loss.angle_width_on_grasps);
  v.section("eval");
  v.key("iou_threshold", c.eval.iou_threshold);
  v.key("top_k", c.eval.top_k);
  v.section("vqvae");
  v.key("num_hiddens", c.model.vqvae.num_hiddens);
  v.key("num_residual_hiddens", c.model.vqvae.num_residual_hiddens);
  v.key("num_residual_layers", c.model.vqvae.num_residual_layers);
  v.key("embedding_dim", c.model.vqvae.embedding_dim);
  v.key("num_embeddings", c.model.vqvae.num_embeddings);
  v.key("commitment_cost", c.model.vqvae.commitment_cost);
  v.key("decay", c.model.vqvae.decay);
  v.key("epsilon", c.model.vqvae.epsilon);
  v.key("restart_dead_codes", c.vqvae.restart_dead_codes);
  v.key("dead_code_threshold", c.vqvae.dead_code_threshold);
  // Written only for the objective that reads them (older resolved configs stay as they were).
  constexpr bool writing = std::is_same_v<std::decay_t<Visitor>, Writer>;
  const bool mean_teacher = !writing || c.train.objective == ObjectiveKind::kMeanTeacher;
  const bool self_training = !writing || c.train.objective == ObjectiveKind::kSelfTraining;
  if (!mean_teacher && !self_training) return;
  v.section("semi");
  if (mean_teacher) {
    v.key("ema_decay", c.semi.ema_decay);
    v.key("consistency_weight", c.semi.consistency_weight);
    v.key("rampup_steps", c.semi.rampup_steps);
    v.key("unlabelled_batch", c.semi.unlabelled_batch);
  }
  v.key("confidence", c.semi.confidence);
  if (mean_teacher) {
    v.key("rotate_deg", c.semi.rotate_deg);
    v.key("translate_px", c.semi.translate_px);
    v.key("scale_min", c.semi.scale_min);
    v.key("scale_max", c.semi.scale_max);
    v.key("flip", c.semi.flip);
    v.key("brightness", c.semi.brightness);
    v.key("contrast", c.semi.contrast);
  }
  if (self_training) {
    v.path("teacher_checkpoint", c.semi.teacher_checkpoint);
    v.key("pseudo_top_k", c.semi.pseudo_top_k);
    v.key("pseudo_min_distance", c.semi.pseudo_min_distance);
    v.key("pseudo_weight", c.semi.pseudo_weight);
  }
}

// Collects the section names in file order.
struct SectionNames {
  std::vector<std::string> names;
  void section(const char* name) { names.emplace_back(name); }
  void augment(const data::AugmentOptions&) { section("augment"); }
  template <typename T>
  void key(const char*, const T&) {}
  template <typename T>
  void path(const char*, const T&) {}
  template <typename T>
  void paths(const char*, const T&) {}
  template <typename T>
  void spec(const char*, const T&) {}
  template <typename E, typename N>
  void choice(const char*, const E&, const N&) {}
};

// Reads the keys of each section from the parsed file; a section's unused keys are errors.
struct Reader {
  const YAML::Node& root;
  const std::string& source;
  const std::filesystem::path& base;  // relative paths of the file are relative to this folder
  const Overrides& overrides;
  std::optional<Section> current;
  void section(const char* name) {
    close();
    current.emplace(root[name], name, source, overrides);
  }
  template <typename T>
  void key(const char* key, T& out) {
    current->get(key, out);
  }
  void path(const char* key, std::string& out) { current->get_path(key, out, base); }
  void paths(const char* key, std::vector<std::string>& out) { current->get_paths(key, out, base); }
  void spec(const char* key, std::string& out) { current->get_spec(key, out, base); }
  template <typename E>
  void choice(const char* key, E& out, const std::vector<std::pair<std::string, E>>& names) {
    current->choose(key, out, names);
  }
  void augment(data::AugmentOptions& a) {
    close();
    if (!root["augment"]) return;
    try {
      a = data::augment_options_from_yaml(root["augment"]);
    } catch (const Error& e) {
      GRASP_FAIL(source, ":", root["augment"].Mark().line + 1, ": augment: ", e.what());
    }
  }
  void close() {
    if (current) current->finish();
    current.reset();
  }
};

// Emits every key, defaults included, so the resolved config alone reproduces a run.
struct Writer {
  YAML::Emitter& e;
  const std::optional<std::filesystem::path>& relative_to;  // the folder of the file written, if any
  bool open = false;
  void section(const char* name) {
    close();
    e << YAML::Key << name << YAML::Value << YAML::BeginMap;
    open = true;
  }
  template <typename T>
  void key(const char* key, const T& value) {
    e << YAML::Key << key << YAML::Value << value;
  }
  template <typename E>
  void choice(const char* key, const E& value, const std::vector<std::pair<std::string, E>>& names) {
    for (const auto& [n, v] : names)
      if (v == value) e << YAML::Key << key << YAML::Value << n;
  }
  std::string portable(const std::string& p) const {
    return relative_to && !p.empty() ? portable_config_path(p, *relative_to) : p;
  }
  void path(const char* name, const std::string& value) { key(name, portable(value)); }
  void paths(const char* name, const std::vector<std::string>& values) {
    std::vector<std::string> out;
    for (const auto& p : values) out.push_back(portable(p));
    key(name, out);
  }
  void spec(const char* name, const std::string& value) {
    key(name, value.rfind("ids:", 0) == 0 && value.size() > 4 ? "ids:" + portable(value.substr(4)) : value);
  }
  void augment(const data::AugmentOptions& a) {
    section("augment");
    data::for_each_augment_field(a, [&](const char* name, const auto& field) { key(name, field); });
  }
  void close() {
    if (open) e << YAML::EndMap;
    open = false;
  }
};

void apply_override(YAML::Node root, const std::string& assignment, Overrides& given) {
  const auto eq = assignment.find('=');
  GRASP_CHECK(eq != std::string::npos && eq > 0, "--set '", assignment, "': expected key=value (e.g. train.epochs=1)");
  const std::string key = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  GRASP_CHECK(parts.size() == 2, "--set '", assignment, "': expected a section.key name such as train.epochs");
  given[key] = assignment;
  YAML::Node section = root[parts[0]];
  if (!section || section.IsNull()) {
    root[parts[0]] = YAML::Node(YAML::NodeType::Map);
    section = root[parts[0]];
  }
  GRASP_CHECK(section.IsMap(), "--set '", assignment, "': expected section '", parts[0], "' to be a mapping in the file");
  try {
    section[parts[1]] = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    GRASP_FAIL("--set '", assignment, "': expected a YAML value after '=', got a parse error: ", e.msg);
  }
}

// train.objective: auto becomes what model.arch trains; an explicit one must suit the architecture.
void resolve_objective(TrainConfig& c) {
  const bool vqvae = c.model.arch == "vqvae";
  if (c.train.objective == ObjectiveKind::kAuto) c.train.objective = vqvae ? ObjectiveKind::kVqvae : ObjectiveKind::kGrasp;
  GRASP_CHECK(vqvae == (c.train.objective == ObjectiveKind::kVqvae), c.source, ": key 'train.objective': ",
              to_string(c.train.objective), " does not train a '", c.model.arch, "' (",
              vqvae ? "a VQ-VAE trains with objective vqvae" : "the vqvae objective trains model.arch vqvae", ")");
}

void check(bool ok, const TrainConfig& c, const std::string& key, const std::string& expected) {
  GRASP_CHECK(ok, c.source, ": key '", key, "': expected ", expected);
}

void validate_semi(const TrainConfig& c) {
  const SemiConfig& m = c.semi;
  check(m.ema_decay >= 0 && m.ema_decay <= 1, c, "semi.ema_decay", "a value in [0, 1]");
  check(m.consistency_weight >= 0 && std::isfinite(m.consistency_weight), c, "semi.consistency_weight", "a number >= 0");
  check(m.rampup_steps >= 0, c, "semi.rampup_steps", "0 or more steps");
  check(m.unlabelled_batch >= 1, c, "semi.unlabelled_batch", "at least 1 crop");
  check(m.confidence > 0 && m.confidence < 1, c, "semi.confidence", "a quality threshold in (0, 1)");
  check(m.rotate_deg >= 0 && m.rotate_deg <= 180, c, "semi.rotate_deg", "degrees in [0, 180]");
  check(m.translate_px >= 0, c, "semi.translate_px", "0 or more pixels");
  check(m.scale_min > 0 && m.scale_min <= m.scale_max && std::isfinite(m.scale_max), c, "semi.scale_min",
        "0 < scale_min <= scale_max");
  check(m.brightness >= 0 && m.brightness < 1, c, "semi.brightness", "a fraction in [0, 1)");
  check(m.contrast >= 0 && m.contrast < 1, c, "semi.contrast", "a fraction in [0, 1)");
  check(c.data.labels != "all", c, "data.labels",
        "a subset of the training images (e.g. train:0.1:1): the mean teacher learns from the ones left unlabelled, "
        "and with 'all' there are none");
}

void validate_self_training(const TrainConfig& c) {
  const SemiConfig& m = c.semi;
  check(!m.teacher_checkpoint.empty(), c, "semi.teacher_checkpoint",
        "the teacher's checkpoint (a grasp model trained on the labelled images, e.g. the supervised run's "
        "checkpoints/best.safetensors)");
  check(m.confidence > 0 && m.confidence < 1, c, "semi.confidence", "a quality threshold in (0, 1)");
  check(m.pseudo_top_k >= 1, c, "semi.pseudo_top_k", "at least 1 rectangle per image");
  check(m.pseudo_min_distance >= 1 && 2 * m.pseudo_min_distance < c.data.output_size, c, "semi.pseudo_min_distance",
        "at least 1 px and less than half of data.output_size (the peak search keeps that far from the border)");
  check(m.pseudo_weight > 0 && std::isfinite(m.pseudo_weight), c, "semi.pseudo_weight", "a positive number");
  check(c.data.labels != "all", c, "data.labels",
        "a subset of the training images (e.g. train:0.1:1): self-training pseudo-labels the ones left unlabelled, "
        "and with 'all' there are none");
  check(c.data.dataset != "jacquard", c, "data.dataset",
        "cornell or synthetic (pseudo-labels are cropped around as Cornell labels are)");
}

void validate(const TrainConfig& c) {
  if (c.train.objective == ObjectiveKind::kMeanTeacher) validate_semi(c);
  if (c.train.objective == ObjectiveKind::kSelfTraining) validate_self_training(c);
  check(c.model.input_channels == 1 || c.model.input_channels == 3 || c.model.input_channels == 4, c,
        "model.input_channels", "1 (depth), 3 (RGB) or 4 (RGB-D)");
  check(c.model.channel_size > 0, c, "model.channel_size", "a positive integer");
  check(c.model.dropout_prob >= 0 && c.model.dropout_prob < 1, c, "model.dropout_prob", "a value in [0, 1)");
  check(c.model.decoder_init == "reinit" || c.model.decoder_init == "vqvae", c, "model.decoder_init",
        "reinit (the paper: a fresh decoder) or vqvae (fine-tune the pretrained one)");
  if (c.model.arch == "rginnet")
    check(!c.model.vqvae_checkpoint.empty(), c, "model.vqvae_checkpoint",
          "the pretrained VQ-VAE checkpoint (an rginnet is trained through a frozen, pretrained VQ-VAE; train one "
          "with model.arch: vqvae, e.g. configs/vqvae_cornell.yaml)");
  if (c.model.uses_vqvae())
    check(c.model.input_channels == 3, c, "model.input_channels", "3 for " + c.model.arch + " (the VQ-VAE reads RGB)");
  check(c.init.checkpoint.empty() || trains_grasp_model(c.train.objective), c, "model.init_checkpoint",
        "a grasp model's checkpoint (only grasp objectives start from one)");
  check(!c.init.checkpoint.empty() || (c.init.reinit.empty() && c.init.freeze.empty()), c, "model.init_reinit",
        "model.init_checkpoint as well (init_reinit and init_freeze name layers of that checkpoint's model)");
  const nn::VQVAEConfig& vq = c.model.vqvae;
  check(vq.num_hiddens >= 2 && vq.num_hiddens % 2 == 0, c, "vqvae.num_hiddens", "an even integer >= 2");
  check(vq.num_residual_hiddens >= 1, c, "vqvae.num_residual_hiddens", "a positive integer");
  check(vq.num_residual_layers >= 0, c, "vqvae.num_residual_layers", ">= 0");
  check(vq.embedding_dim >= 1, c, "vqvae.embedding_dim", "a positive integer");
  check(vq.num_embeddings >= 1, c, "vqvae.num_embeddings", "a positive integer");
  check(vq.commitment_cost >= 0 && std::isfinite(vq.commitment_cost), c, "vqvae.commitment_cost", "a number >= 0");
  check(vq.decay >= 0 && vq.decay < 1, c, "vqvae.decay", "a value in [0, 1)");
  check(vq.epsilon > 0 && std::isfinite(vq.epsilon), c, "vqvae.epsilon", "a positive number");
  check(c.vqvae.dead_code_threshold >= 0, c, "vqvae.dead_code_threshold", "a number >= 0");

  check(!c.data.root.empty(), c, "data.root", "the dataset folder");
  check(c.data.dataset == "cornell" || c.data.dataset == "jacquard" || c.data.dataset == "synthetic", c, "data.dataset",
        "cornell, jacquard or synthetic");
  check(c.data.val_fraction >= 0 && c.data.val_fraction < 1, c, "data.val_fraction", "a value in [0, 1)");
  check(c.data.jacquard_depth == "perfect" || c.data.jacquard_depth == "stereo", c, "data.jacquard_depth",
        "perfect or stereo");
  check(c.data.output_size >= 32, c, "data.output_size", "at least 32");
  check(c.data.min_valid_depth >= 0 && c.data.min_valid_depth <= 1, c, "data.min_valid_depth", "a fraction in [0, 1]");
  check(c.train.epochs >= 1, c, "train.epochs", "at least 1");
  check(c.train.batch_size >= 1, c, "train.batch_size", "at least 1");
  check(c.train.steps_per_epoch >= 0, c, "train.steps_per_epoch", "0 (one pass) or a positive count");
  check(c.train.early_stopping_patience >= 0, c, "train.early_stopping_patience", ">= 0");
  check(c.train.select_on == "val" || c.train.select_on == "test", c, "train.select_on", "val or test");
  check(c.train.select_metric == "accuracy" || c.train.select_metric == "loss", c, "train.select_metric",
        "accuracy or loss");
  check(c.train.val_every >= 1, c, "train.val_every", "at least 1");
  check(c.train.on_nonfinite == "stop" || c.train.on_nonfinite == "skip", c, "train.on_nonfinite",
        "stop (end the run at a non-finite loss or gradient) or skip (leave that step out, count it)");
  check(c.train.max_nonfinite_in_a_row >= 1, c, "train.max_nonfinite_in_a_row",
        "at least 1 (skipped non-finite steps in a row before the run stops)");
  check(c.train.precision == "fp32" || c.train.precision == "bf16", c, "train.precision",
        "fp32 or bf16, got '" + c.train.precision + "'");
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

const std::vector<std::pair<std::string, ObjectiveKind>>& objective_names() {
  static const std::vector<std::pair<std::string, ObjectiveKind>> names = {
      {"auto", ObjectiveKind::kAuto},
      {"grasp", ObjectiveKind::kGrasp},
      {"vqvae", ObjectiveKind::kVqvae},
      {"mean_teacher", ObjectiveKind::kMeanTeacher},
      {"self_training", ObjectiveKind::kSelfTraining}};
  return names;
}

bool trains_grasp_model(ObjectiveKind kind) {
  return kind == ObjectiveKind::kGrasp || kind == ObjectiveKind::kMeanTeacher || kind == ObjectiveKind::kSelfTraining;
}

std::string to_string(ObjectiveKind kind) {
  for (const auto& [n, k] : objective_names())
    if (k == kind) return n;
  return "?";
}

TrainConfig parse_config(const std::string& text, const std::string& source, const std::vector<std::string>& overrides,
                         const std::filesystem::path& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    GRASP_FAIL(source, ":", e.mark.line + 1, ": invalid YAML: ", e.msg);
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  GRASP_CHECK(root.IsMap(), source, ": expected a mapping of sections (model, data, train, ...)");
  Overrides given;
  for (const auto& o : overrides) apply_override(root, o, given);
  TrainConfig c;
  c.source = source;
  SectionNames sections;
  visit_keys(c, sections);
  for (const auto& kv : root) {
    GRASP_CHECK(kv.first.IsScalar(), source, ":", kv.first.Mark().line + 1,
                ": expected section names, got a list or mapping as a key");
    const std::string k = kv.first.as<std::string>();
    if (std::find(sections.names.begin(), sections.names.end(), k) != sections.names.end()) continue;
    std::string known;
    for (const auto& n : sections.names) known += (known.empty() ? "" : ", ") + n;
    std::string where = str_cat(source, ":", kv.first.Mark().line + 1, ": ");
    for (const auto& [dotted, assignment] : given)
      if (dotted.substr(0, dotted.find('.')) == k) where = str_cat("--set '", assignment, "': ");
    const std::string hint = did_you_mean(k, sections.names);
    GRASP_FAIL(where, "unknown section '", k, "'", hint.empty() ? str_cat(" (known: ", known, ")") : hint);
  }
  Reader reader{root, source, base_dir, given, std::nullopt};
  visit_keys(c, reader);
  reader.close();
  resolve_objective(c);
  validate(c);
  return c;
}

TrainConfig load_config(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  GRASP_CHECK(in.good(), path.string(), ": cannot open configuration file", did_you_mean_path(path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path.string(), overrides, path.parent_path().empty() ? "." : path.parent_path());
}

std::string to_yaml(const TrainConfig& c, const std::optional<std::filesystem::path>& relative_to) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  Writer writer{e, relative_to};
  visit_keys(c, writer);
  writer.close();
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void check_paths(const TrainConfig& c) {
  namespace fs = std::filesystem;
  std::vector<std::string> missing;
  // What to do about a missing path, where the product knows.
  auto hint = [&](const std::string& key, const std::string& path) -> std::string {
    std::error_code ec;
    const fs::path shared = fs::absolute(shared_dir()).lexically_normal();
    if (!fs::exists(shared, ec) && fs::absolute(path).lexically_normal().string().rfind(shared.string(), 0) == 0)
      return str_cat(" (the shared folder ${GRASP_SHARED_DIR} is ", shared.string(),
                     ", which does not exist: set GRASP_SHARED_DIR to the folder that holds data/)");
    if (key == "model.vqvae_checkpoint")
      return " (an rginnet trains through a pretrained VQ-VAE: train one first, e.g. grasp train "
             "configs/vqvae_cornell.yaml --out runs/vqvae_cornell)";
    return "";
  };
  auto need = [&](const std::string& key, const std::string& path, bool folder) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (!fs::exists(st))
      missing.push_back(str_cat("key '", key, "': ", path, " does not exist", did_you_mean_path(path), hint(key, path)));
    else if (folder && !fs::is_directory(st))
      missing.push_back(str_cat("key '", key, "': ", path, " is a file, expected a dataset folder"));
    else if (!folder && fs::is_directory(st))
      missing.push_back(str_cat("key '", key, "': ", path, " is a folder, expected a checkpoint file"));
  };
  need("data.root", c.data.root, true);
  for (const auto& r : c.data.unlabelled_roots) need("data.unlabelled_roots", r, true);
  if (c.model.arch == "rginnet" && !c.model.vqvae_checkpoint.empty())
    need("model.vqvae_checkpoint", c.model.vqvae_checkpoint, false);
  if (!c.init.checkpoint.empty()) need("model.init_checkpoint", c.init.checkpoint, false);
  if (c.train.objective == ObjectiveKind::kSelfTraining && !c.semi.teacher_checkpoint.empty())
    need("semi.teacher_checkpoint", c.semi.teacher_checkpoint, false);
  for (const auto& [key, spec] : {std::pair{"data.split", c.data.split}, {"data.labels", c.data.labels}})
    if (spec.rfind("ids:", 0) == 0 && spec.size() > 4) {
      const std::string file = spec.substr(4);
      std::error_code ec;
      if (!fs::is_regular_file(file, ec))
        missing.push_back(str_cat("key '", key, "': ids file ", file, fs::exists(file, ec) ? " is not a file" : " does not exist",
                                  did_you_mean_path(file)));
    }
  if (missing.empty()) return;
  std::string text;
  for (const auto& m : missing) {
    if (!text.empty()) text += "; ";
    text += m;
  }
  GRASP_FAIL(c.source, ": ", missing.size() == 1 ? "" : str_cat(missing.size(), " paths are wrong: "), text);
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
