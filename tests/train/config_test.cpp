// Training configuration: parsing, overrides, strict keys with file:line messages, schedules.
#include "train/config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/check.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"

using namespace grasp;
using namespace grasp::train;

static std::string error_of(const std::string& yaml, std::vector<std::string> sets = {}) {
  try {
    parse_config(yaml, "cfg.yaml", sets);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TrainConfig, ParsesSectionsAndOverrides) {
  const auto c = parse_config("model:\n  arch: grconvnet\n  channel_size: 16\ndata:\n  root: /data\n  split: fold:1/5\n"
                              "train:\n  epochs: 3\noptim:\n  name: sgd\n  lr: 0.01\n",
                              "cfg.yaml", {"train.epochs=1", "train.batch_size=4", "augment.flip=true"});
  EXPECT_EQ(c.model.arch, "grconvnet");
  EXPECT_EQ(c.model.channel_size, 16);
  EXPECT_EQ(c.data.split, "fold:1/5");
  EXPECT_EQ(c.train.epochs, 1);
  EXPECT_EQ(c.train.batch_size, 4);
  EXPECT_EQ(c.optim.name, "sgd");
  EXPECT_TRUE(c.augment.flip);
  // the resolved YAML parses back to the same configuration
  const auto again = parse_config(to_yaml(c), "resolved.yaml");
  EXPECT_EQ(to_yaml(again), to_yaml(c));
}

// The augment fields in for_each_augment_field order, as numbers.
static std::vector<double> augment_fields(const data::AugmentOptions& o) {
  std::vector<double> v;
  data::for_each_augment_field(o, [&](const char*, const auto& field) { v.push_back(double(field)); });
  return v;
}

TEST(TrainConfig, EveryAugmentFieldSurvivesTheResolvedConfig) {
  const auto c = parse_config("data:\n  root: x\naugment:\n  rotate90: true\n  zoom: [0.6, 0.9]\n  rotate_deg: 12\n"
                              "  translate_px: 7\n  flip: true\n  brightness: 0.2\n  contrast: 0.3\n  depth_ramp: 0.002\n",
                              "cfg.yaml");
  const std::vector<double> set = augment_fields(c.augment), defaults = augment_fields({});
  ASSERT_EQ(set.size(), defaults.size());
  for (size_t i = 0; i < set.size(); ++i) EXPECT_NE(set[i], defaults[i]) << "field " << i << " left at its default";
  EXPECT_EQ(augment_fields(parse_config(to_yaml(c), "resolved.yaml").augment), set);
  EXPECT_NE(error_of("data:\n  root: x\naugment:\n  zoom_max: 1\n  spin: 3\n").find("got \"spin\""), std::string::npos);
  EXPECT_NE(error_of("data:\n  root: x\naugment:\n  translate_px: wide\n").find("translate_px"), std::string::npos);
}

TEST(TrainConfig, LossAndTargetOptions) {
  const auto d = parse_config("data:\n  root: x\n", "cfg.yaml");
  EXPECT_EQ(d.loss.kind, "smooth_l1");  // the reference's loss by default
  EXPECT_EQ(d.loss.grasp_pixel_weight, 1.f);
  EXPECT_FALSE(d.loss.angle_width_on_grasps);
  const auto c = parse_config("data:\n  root: x\nloss:\n  grasp_pixel_weight: 10\n  angle_width_on_grasps: true\n",
                              "cfg.yaml");
  EXPECT_EQ(c.loss.grasp_pixel_weight, 10.f);
  EXPECT_TRUE(c.loss.angle_width_on_grasps);
  EXPECT_EQ(to_yaml(parse_config(to_yaml(c), "resolved.yaml")), to_yaml(c));
  EXPECT_NE(error_of("data:\n  root: x\n", {"loss.grasp_pixel_weight=0"}).find("loss.grasp_pixel_weight"),
            std::string::npos);
  EXPECT_NE(error_of("data:\n  root: x\n", {"loss.angle_width_on_grasps=maybe"}).find("true or false"),
            std::string::npos);
  EXPECT_NE(error_of("data:\n  root: x\n", {"loss.beta=0"}).find("loss.beta"), std::string::npos);
  EXPECT_EQ(d.train.select_metric, "accuracy");
  EXPECT_EQ(parse_config("data:\n  root: x\n", "cfg.yaml", {"train.select_metric=loss"}).train.select_metric, "loss");
  EXPECT_NE(error_of("data:\n  root: x\n", {"train.select_metric=iou"}).find("accuracy or loss"), std::string::npos);
  EXPECT_EQ(d.data.target_quality, "box");  // the reference's targets by default
  EXPECT_EQ(d.data.target_width_scale, 0.0);
  const auto g = parse_config("data:\n  root: x\n  target_quality: gaussian\n  target_width_scale: 150\n", "cfg.yaml");
  EXPECT_EQ(g.data.target_quality, "gaussian");
  EXPECT_EQ(g.data.target_width_scale, 150.0);
  EXPECT_EQ(to_yaml(parse_config(to_yaml(g), "resolved.yaml")), to_yaml(g));
  EXPECT_NE(error_of("data:\n  root: x\n", {"data.target_quality=disc"}).find("box or gaussian"), std::string::npos);
  EXPECT_NE(error_of("data:\n  root: x\n", {"data.target_width_scale=-1"}).find("data.target_width_scale"),
            std::string::npos);
}

TEST(TrainConfig, UnknownKeysAndWrongTypesNameFileLineAndKey) {
  EXPECT_EQ(error_of("data:\n  root: x\ntrain:\n  epochz: 3\n").rfind("cfg.yaml:4: unknown key 'train.epochz'", 0), 0u)
      << error_of("data:\n  root: x\ntrain:\n  epochz: 3\n");
  const std::string t = error_of("data:\n  root: x\ntrain:\n  epochs: many\n");
  EXPECT_NE(t.find("cfg.yaml:4"), std::string::npos) << t;
  EXPECT_NE(t.find("'train.epochs': expected an integer, got 'many'"), std::string::npos) << t;
  EXPECT_NE(error_of("modle:\n  arch: ginnet\n").find("unknown section 'modle'"), std::string::npos);
  EXPECT_NE(error_of("data:\n  root: x\noptim:\n  lr: -1\n").find("optim.lr"), std::string::npos);
  EXPECT_NE(error_of("train:\n  epochs: 1\n").find("data.root"), std::string::npos);
  EXPECT_NE(error_of("data:\n  root: x\n", {"train.epochs"}).find("key=value"), std::string::npos);
  EXPECT_NE(error_of("data: [1, 2\n").find("invalid YAML"), std::string::npos);
}

TEST(TrainConfig, PrecisionDefaultsToFp32AcceptsBf16AndNamesTheKeyOtherwise) {
  EXPECT_EQ(parse_config("data:\n  root: x\n", "cfg.yaml").train.precision, "fp32");
  const TrainConfig c = parse_config("data:\n  root: x\ntrain:\n  precision: bf16\n", "cfg.yaml");
  EXPECT_EQ(c.train.precision, "bf16");
  const std::string yaml = to_yaml(c);
  EXPECT_NE(yaml.find("precision: bf16"), std::string::npos) << "the resolved config keeps it:\n" << yaml;
  EXPECT_EQ(parse_config(yaml, "resolved.yaml").train.precision, "bf16");
  EXPECT_NE(to_yaml(parse_config("data:\n  root: x\n", "cfg.yaml")).find("precision: fp32"), std::string::npos);
  EXPECT_EQ(error_of("data:\n  root: x\n", {"train.precision=fp16"}),
            "cfg.yaml: key 'train.precision': expected fp32 or bf16, got 'fp16'");
  EXPECT_EQ(error_of("data:\n  root: x\ntrain:\n  precision: BF16\n"),
            "cfg.yaml: key 'train.precision': expected fp32 or bf16, got 'BF16'");
}

TEST(TrainConfig, LearningRateSchedules) {
  ScheduleConfig s;
  EXPECT_FLOAT_EQ(scheduled_lr(s, 1e-3f, 7, 10), 1e-3f);
  s.name = "step";
  s.step_epochs = 2;
  s.gamma = 0.5f;
  EXPECT_FLOAT_EQ(scheduled_lr(s, 1.f, 0, 10), 1.f);
  EXPECT_FLOAT_EQ(scheduled_lr(s, 1.f, 5, 10), 0.25f);
  s.name = "cosine";
  s.min_lr = 0.1f;
  EXPECT_FLOAT_EQ(scheduled_lr(s, 1.f, 0, 11), 1.f);
  EXPECT_NEAR(scheduled_lr(s, 1.f, 5, 11), 0.55f, 1e-6);
  EXPECT_NEAR(scheduled_lr(s, 1.f, 10, 11), 0.1f, 1e-6);
  s.warmup_epochs = 3;
  EXPECT_NEAR(scheduled_lr(s, 1.f, 0, 11), 0.25f, 1e-6);
}

TEST(TrainConfig, EveryShippedTrainingConfigLoads) {
  // configs/*.yaml at the top level are training configurations (cameras/ and robots/ are not)
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(GRASP_SOURCE_DIR) / "configs")) {
    if (e.path().extension() != ".yaml") continue;
    SCOPED_TRACE(e.path().string());
    const TrainConfig c = load_config(e.path());
    EXPECT_FALSE(c.data.root.empty());
    EXPECT_EQ(to_yaml(parse_config(to_yaml(c), "resolved.yaml")), to_yaml(c));
    ++n;
  }
  EXPECT_GE(n, 6);  // the five and ginnet_cornell75
}

// The few-label configs are the sweep's recipes (scripts/sweep_splits.sh: configs/rginnet_cornell.yaml
// with the method's keys), so that their comments' measurements are theirs.
TEST(TrainConfig, TheFewLabelConfigsAreTheSweepsRecipes) {
  const std::filesystem::path configs = std::filesystem::path(GRASP_SOURCE_DIR) / "configs";
  const std::vector<std::string> rgbd{"model.arch=ginnet", "model.input_channels=4", "model.vqvae_checkpoint="};
  EXPECT_EQ(to_yaml(load_config(configs / "few_labels_cornell.yaml")), to_yaml(load_config(configs / "rginnet_cornell.yaml", rgbd)));
  std::vector<std::string> st = rgbd;
  st.insert(st.end(), {"train.objective=self_training", "semi.teacher_checkpoint=" + (configs / "../runs/few_labels_cornell/checkpoints/best.safetensors").string()});
  EXPECT_EQ(to_yaml(load_config(configs / "self_training_cornell.yaml")), to_yaml(load_config(configs / "rginnet_cornell.yaml", st)));
  // The synthetic pretraining trains the cells' model with their schedule, targets and loss; only
  // its data (synthetic scenes, with validation and test scenes) differs.
  const TrainConfig cell = load_config(configs / "few_labels_cornell.yaml");
  TrainConfig synth = load_config(configs / "synth_pretrain_cornell.yaml");
  EXPECT_EQ(synth.data.dataset, "synthetic");
  EXPECT_EQ(synth.data.target_quality, cell.data.target_quality);
  EXPECT_EQ(synth.data.target_width_scale, cell.data.target_width_scale);
  EXPECT_EQ(synth.data.output_size, cell.data.output_size);
  synth.data = cell.data;
  EXPECT_EQ(to_yaml(synth), to_yaml(cell));
}

// The config's YAML with data.root as the folder it names (a shared folder reached through a
// symbolic link is the same folder): configs embedded before paths became file-relative name the
// shared folder from the repository root, the recipes through ${GRASP_SHARED_DIR}.
static std::string yaml_same_root(TrainConfig c) {
  c.data.root = std::filesystem::weakly_canonical(c.data.root).string();
  return to_yaml(c);
}

// models/ginnet_cornell75.safetensors (issue 6) was trained by configs/ginnet_cornell75.yaml on
// every image (data.split=all): the resolved config in its metadata is that file's, so the model
// and its recipe cannot drift apart.
TEST(TrainConfig, CommittedCornell75ModelWasTrainedByItsConfig) {
  const auto root = std::filesystem::path(GRASP_SOURCE_DIR);
  const auto meta = nn::read_checkpoint_meta(read_safetensors(root / "models/ginnet_cornell75.safetensors"));
  ASSERT_TRUE(meta.has_value());
  // Configs embedded before paths became file-relative name them from the repository root.
  const TrainConfig trained = parse_config(meta->config_yaml, "models/ginnet_cornell75.safetensors", {}, root);
  const TrainConfig recipe = load_config(root / "configs/ginnet_cornell75.yaml", {"data.split=all"});
  EXPECT_EQ(yaml_same_root(trained), yaml_same_root(recipe));
}

// models/vqvae_cornell75.safetensors (issue 17) is configs/vqvae_cornell.yaml on every image
// (data.split=all, one thread), exported without optimizer state (grasp export --weights).
TEST(TrainConfig, CommittedVqvaeModelWasTrainedByItsConfigAndHoldsWeightsOnly) {
  const auto root = std::filesystem::path(GRASP_SOURCE_DIR);
  const SafeTensorsFile file = read_safetensors(root / "models/vqvae_cornell75.safetensors");
  const auto meta = nn::read_checkpoint_meta(file);
  ASSERT_TRUE(meta.has_value());
  EXPECT_EQ(meta->model.arch, "vqvae");
  const TrainConfig trained = parse_config(meta->config_yaml, "models/vqvae_cornell75.safetensors", {}, root);
  const TrainConfig recipe = load_config(root / "configs/vqvae_cornell.yaml", {"data.split=all", "train.threads=1"});
  EXPECT_EQ(yaml_same_root(trained), yaml_same_root(recipe));
  for (const auto& [name, t] : file.tensors) EXPECT_NE(name.rfind("optim.", 0), 0u) << name;
  EXPECT_EQ(file.metadata.count("generator"), 0u);
  EXPECT_EQ(file.metadata.at("weights_only"), "true");
}

// models/{rginnet,ginnet_rgb}_cornell75_f{0.1,0.5}.safetensors (issue 17) are what
// scripts/train_few_label_models.sh trains: configs/rginnet_cornell.yaml on every image with the
// labels at fraction F (seed 1), the RGI-NNet on the committed VQ-VAE; weights only; and each
// baseline was trained on exactly its RGI-NNet's labelled images (the `train` lines beside them).
TEST(TrainConfig, CommittedFewLabelModelsWereTrainedByTheirScriptOnTheSameLabelledImages) {
  const auto root = std::filesystem::path(GRASP_SOURCE_DIR);
  auto train_ids = [&](const std::string& stem) {
    std::ifstream in(root / ("models/" + stem + "_split.txt"));
    EXPECT_TRUE(in) << stem << "_split.txt";
    std::vector<std::string> ids;
    for (std::string line; std::getline(in, line);)
      if (line.rfind("train ", 0) == 0) ids.push_back(line.substr(6));
    return ids;
  };
  for (const std::string f : {"0.1", "0.5"}) {
    for (const std::string method : {"rginnet", "ginnet_rgb"}) {
      const std::string stem = method + "_cornell75_f" + f;
      SCOPED_TRACE(stem);
      const SafeTensorsFile file = read_safetensors(root / ("models/" + stem + ".safetensors"));
      const auto meta = nn::read_checkpoint_meta(file);
      ASSERT_TRUE(meta.has_value());
      EXPECT_EQ(meta->model.arch, method == "rginnet" ? "rginnet" : "ginnet");
      EXPECT_EQ(meta->model.input_channels, 3);
      std::vector<std::string> sets = {"data.split=all", "data.labels=train:" + f + ":1", "data.val_fraction=0",
                                       "train.early_stopping_patience=0", "train.seed=1", "train.threads=1",
                                       "model.input_channels=3"};
      if (method == "rginnet")
        sets.insert(sets.end(), {"model.arch=rginnet", "model.vqvae_checkpoint=" + (root / "models/vqvae_cornell75.safetensors").string()});
      else
        sets.push_back("model.arch=ginnet");
      const TrainConfig trained = parse_config(meta->config_yaml, stem, {}, root);  // repository-relative (before file-relative paths)
      EXPECT_EQ(yaml_same_root(trained), yaml_same_root(load_config(root / "configs/rginnet_cornell.yaml", sets)));
      for (const auto& [name, t] : file.tensors) EXPECT_NE(name.rfind("optim.", 0), 0u) << name;
      EXPECT_EQ(file.metadata.at("weights_only"), "true");
    }
    const std::vector<std::string> ids = train_ids("rginnet_cornell75_f" + f);
    EXPECT_EQ(ids.size(), size_t(f == "0.1" ? 7 : 37));  // 75 images, floor(75 F)
    EXPECT_EQ(ids, train_ids("ginnet_rgb_cornell75_f" + f));
  }
}

// train.objective: resolved once where the config is read (auto: by model.arch), written resolved.
TEST(TrainObjective, ResolvedOnceFromTheArchitectureOrNamedAndCheckedAgainstIt) {
  const std::string base = "model: {arch: ARCH}\ndata: {root: somewhere}\n";
  auto with = [&](const std::string& arch, const std::vector<std::string>& sets = {}) {
    std::string text = base;
    text.replace(text.find("ARCH"), 4, arch);
    return parse_config(text, "t.yaml", sets);
  };
  EXPECT_EQ(with("ginnet").train.objective, ObjectiveKind::kGrasp);
  EXPECT_EQ(with("rginnet", {"model.input_channels=3", "model.vqvae_checkpoint=x"}).train.objective, ObjectiveKind::kGrasp);
  EXPECT_EQ(with("vqvae", {"model.input_channels=3"}).train.objective, ObjectiveKind::kVqvae);
  EXPECT_EQ(with("ginnet", {"train.objective=grasp"}).train.objective, ObjectiveKind::kGrasp);
  EXPECT_NE(to_yaml(with("ginnet")).find("  objective: grasp\n"), std::string::npos) << "written resolved";
  auto error_of = [&](const std::string& arch, const std::vector<std::string>& sets) {
    try {
      with(arch, sets);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("ginnet", {"train.objective=meanteacher"})
                .find("key 'train.objective': expected one of auto, grasp, vqvae, mean_teacher, self_training, got 'meanteacher' "
                      "(did you mean 'mean_teacher'?)"),
            std::string::npos);
  EXPECT_NE(error_of("vqvae", {"model.input_channels=3", "train.objective=grasp"})
                .find("key 'train.objective': grasp does not train a 'vqvae'"),
            std::string::npos);
  EXPECT_NE(error_of("ginnet", {"train.objective=vqvae"}).find("vqvae does not train a 'ginnet'"), std::string::npos);
}
