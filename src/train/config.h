// Training configuration: typed, validated structs read from YAML (+ --set overrides), and back.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "data/augment.h"
#include "nn/loss.h"
#include "nn/models/grasp_model.h"

namespace grasp::train {

struct DataConfig {
  std::string root;                 // dataset folder
  std::string dataset = "cornell";  // cornell | jacquard | synthetic (Cornell layout)
  std::string split = "seq:0.9";    // train/test split spec (data/split.h)
  std::string labels = "all";       // label fraction of the training images (RGI-NNet)
  double val_fraction = 0.1;        // validation images drawn from the training ids (never the test ids)
  uint64_t val_seed = 7;
  std::string jacquard_depth = "perfect";  // perfect | stereo
  // An image with fewer valid depth pixels (finite, >= 0) than this fraction is an error; missing
  // pixels of the others are filled (data/depth_validity.h). Not applied when the model reads no depth.
  double min_valid_depth = 0.01;
  int output_size = 224;
  // Training targets (data/targets.h): quality "box" (the reference) or "gaussian" (peaks at grasp
  // centres); the width map divides by width_scale pixels, 0 = output_size / 2 as the reference
  // (which post-processing then multiplies by 150: REFERENCE.md known bug 4), 150 = consistent.
  std::string target_quality = "box";
  double target_width_scale = 0;
  // VQ-VAE pretraining (model.arch vqvae): which images it sees, without their labels. A split spec
  // over data.root (data/split.h: its train side is used), or "" = every image but the test split;
  // unlabelled_include_test adds the test images (the original did: "reference protocol").
  std::string unlabelled;
  bool unlabelled_include_test = false;
  std::vector<std::string> unlabelled_roots;  // extra folders of the same layout, every image used
};

// VQ-VAE training options (the architecture is model.vqvae).
struct VQVAETrainConfig {
  // Codes whose EMA cluster size falls below dead_code_threshold are dead (counted every
  // validation); with restart_dead_codes they are moved onto encoder outputs of the current batch.
  bool restart_dead_codes = false;
  double dead_code_threshold = 1e-3;
};

// What a run optimises (train.objective), resolved once where the config is read. auto (the
// default) resolves by model.arch: vqvae trains a VQ-VAE, every other architecture the grasp loss.
// mean_teacher: the grasp loss on labelled images plus consistency with an EMA teacher on the
// unlabelled ones (the semi section). self_training: the grasp loss on the labelled images and on the
// unlabelled ones with a teacher's confident grasps as their labels (semi.teacher_checkpoint).
enum class ObjectiveKind { kAuto, kGrasp, kVqvae, kMeanTeacher, kSelfTraining };
// The names the config uses, in the order error messages list them ("auto" included).
const std::vector<std::pair<std::string, ObjectiveKind>>& objective_names();
std::string to_string(ObjectiveKind kind);
// Whether the objective trains a grasp model (grasp, mean_teacher, self_training), as opposed to a VQ-VAE.
bool trains_grasp_model(ObjectiveKind kind);

struct TrainLoopConfig {
  ObjectiveKind objective = ObjectiveKind::kAuto;  // never kAuto once a config is loaded
  int epochs = 30;
  int batch_size = 8;
  int steps_per_epoch = 0;      // 0: one pass over the training images; >0: that many batches
  uint64_t seed = 123;
  int early_stopping_patience = 0;  // epochs without validation improvement before stopping; 0 = off
  std::string select_on = "val";    // val (honest) | test (the reference protocol, labelled as such)
  // accuracy: the best epoch has the highest validation accuracy, ties -> lower validation loss;
  // loss: the lowest validation loss (steadier than the accuracy of a handful of images).
  std::string select_metric = "accuracy";
  int val_every = 1;                // validate every N epochs
  int max_val_images = 0;           // 0: all validation images
  int threads = 0;                  // OpenMP threads; 0 = all cores
  // A step whose loss or any gradient is not finite: stop (the run ends, naming the step, its images
  // and the last good checkpoint) or skip (not applied, counted in metrics.csv's nonfinite_skipped;
  // max_nonfinite_in_a_row skipped steps in a row stop the run as stop does).
  std::string on_nonfinite = "stop";
  int max_nonfinite_in_a_row = 5;
  // Data-parallel runs (mpirun -np P grasp train): batch norm over the global batch (allreduce of
  // its statistics, forward and backward) instead of each rank's shard, as PyTorch's SyncBatchNorm.
  bool sync_batchnorm = false;
  // Arithmetic of the convolution GEMMs for the whole run: fp32, or bf16 (bfloat16 products with
  // float32 accumulation, kernels/bgemm.h; needs AVX512_BF16). Master weights, batch-norm
  // statistics, the loss, the optimizer state and the checkpoints stay float32 either way.
  std::string precision = "fp32";
};

struct OptimConfig {
  std::string name = "adam";  // adam | sgd
  float lr = 1e-3f;
  float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  float momentum = 0.9f;
  float weight_decay = 0.f;
};

struct ScheduleConfig {
  std::string name = "constant";  // constant | step | cosine
  int step_epochs = 10;           // step: multiply by gamma every step_epochs
  float gamma = 0.1f;
  float min_lr = 0.f;             // cosine: final learning rate
  int warmup_epochs = 0;          // linear warm-up (any schedule)
};

// loss.kind (smooth_l1 | mse), loss.beta, loss.grasp_pixel_weight, loss.angle_width_on_grasps.
using LossConfig = nn::GraspLossOptions;

struct EvalConfig {
  double iou_threshold = 0.25;
  int top_k = 1;
};

// Where a grasp model's weights start (the model section's init_* keys): a checkpoint of the same
// architecture and input channels (e.g. GI-NNet pretrained on `grasp synth` scenes), some layers of it
// initialised afresh, some frozen. Names are state-dict prefixes ("conv1" covers conv1.weight and
// conv1.bias; "inception1" every tensor below it).
struct ModelInitConfig {
  std::string checkpoint;               // "" = the architecture's own initialisation
  std::vector<std::string> reinit;      // layers that keep their fresh initialisation
  std::vector<std::string> freeze;      // layers that take no gradient (requires_grad false)
};

// The semi section (train.objective mean_teacher): each step adds, to the labelled batch's grasp
// loss, consistency_weight x ramp(step) x the grasp loss between the student's maps of a strong view
// (a random similarity transform T of the unlabelled crop, photometric jitter on RGB) and T applied
// to the EMA teacher's maps of the plain crop, where the teacher's quality is above confidence.
struct SemiConfig {
  double ema_decay = 0.99;          // teacher = decay teacher + (1 - decay) student, after every step
  double consistency_weight = 1.0;  // 0: supervised training exactly
  int rampup_steps = 200;           // weight x exp(-5 (1 - step / rampup)^2) before, 1 after
  int unlabelled_batch = 4;         // unlabelled crops per step
  double confidence = 0.5;          // teacher quality threshold in (0, 1)
  double rotate_deg = 30;           // T: rotation uniform in [-rotate_deg, rotate_deg]
  int translate_px = 16;            // T: shift uniform in [-translate_px, translate_px] per axis
  double scale_min = 0.9, scale_max = 1.1;  // T: scale uniform in [scale_min, scale_max]
  bool flip = true;                 // T: mirror with probability 1/2
  double brightness = 0.1;          // strong view: RGB offset in [-b, b]
  double contrast = 0.2;            // strong view: RGB scaled by [1 - c, 1 + c] about its mean
  // train.objective self_training (Noisy Student's round, without the noise a grasp loss cannot take):
  // the teacher's grasps on each unlabelled training image with quality above `confidence` (at most
  // pseudo_top_k, read as grasp predict --crop center reads a frame) become its rectangles, through the
  // same target builder as real labels; images with none are left out. Further rounds: train again
  // with the student's checkpoint as the teacher.
  std::string teacher_checkpoint;   // a grasp checkpoint (any input channels; typically the supervised run's)
  int pseudo_top_k = 3;             // rectangles per image at most
  int pseudo_min_distance = 20;     // px between the teacher's peaks and from the crop's border (predict's --min-distance)
  double pseudo_weight = 0.5;       // loss weight of a pseudo-labelled image (a labelled one: 1)
};

struct TrainConfig {
  nn::ModelConfig model;
  ModelInitConfig init;  // YAML: model.init_checkpoint, model.init_reinit, model.init_freeze
  DataConfig data;
  data::AugmentOptions augment = data::AugmentOptions::reference();
  TrainLoopConfig train;
  OptimConfig optim;
  ScheduleConfig schedule;
  LossConfig loss;
  EvalConfig eval;
  VQVAETrainConfig vqvae;
  SemiConfig semi;
  std::string source;  // file it came from
};

// Reads `path`, applies the `key=value` overrides (dotted keys, YAML values), validates. Unknown keys,
// wrong types and bad values throw grasp::Error naming the file, line and key (or the --set option
// that gave it), with the closest known name when it looks like a typo.
// Path keys (model.vqvae_checkpoint, model.init_checkpoint, data.root, data.unlabelled_roots,
// semi.teacher_checkpoint) follow
// common/paths.h resolve_config_path: ${VAR} expands; a relative path in the file is relative to
// the file's folder (parse_config: to base_dir, "" = the working directory), one given by --set to
// the working directory. The loaded config holds them usable from the working directory.
TrainConfig load_config(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});
TrainConfig parse_config(const std::string& yaml_text, const std::string& source,
                         const std::vector<std::string>& overrides = {}, const std::filesystem::path& base_dir = {});

// The resolved configuration as YAML (every field, loadable by parse_config). For a file written in
// folder `relative_to`, paths are written as that file must say them (common/paths.h
// portable_config_path: under the shared folder as ${GRASP_SHARED_DIR}/..., others relative to the
// folder); without it, as the config holds them (--print-config).
std::string to_yaml(const TrainConfig& config, const std::optional<std::filesystem::path>& relative_to = std::nullopt);

// Every path the run reads exists (data.root and data.unlabelled_roots folders, the checkpoints of
// model.vqvae_checkpoint and model.init_checkpoint); else one grasp::Error naming each missing one
// with its key (and the closest existing name). Run before anything is written.
void check_paths(const TrainConfig& config);

// Learning rate at the start of `epoch` (0-based) for `schedule` and base rate `lr`.
float scheduled_lr(const ScheduleConfig& schedule, float lr, int epoch, int epochs);

}  // namespace grasp::train
