// The mean-teacher objective: with consistency weight 0 it is supervised training bit for bit; the
// teacher follows the EMA of the student and takes no gradient; a resume inside an epoch continues
// exactly (student, teacher and the unlabelled stream); the consistency term is logged and moves the
// weights; bad settings are one-line errors naming their key.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "nn/serialize.h"
#include "support/error_of.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "support/tiny_config.h"
#include "train/mean_teacher_objective.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;
using grasp::testing::error_of;
using grasp::testing::losses_of;
using grasp::testing::metrics_rows;
using grasp::testing::slurp;
namespace fs = std::filesystem;

namespace {

// Tiny GI-NNet runs with 10 % of the training images labelled (the rest is the unlabelled pool).
TrainConfig tiny(const fs::path& root, std::vector<std::string> sets) {
  sets.push_back("data.labels=train:0.1:1");
  sets.push_back("data.val_fraction=0.2");
  return grasp::testing::tiny_config(root, sets);
}

RunOptions quiet(const fs::path& dir) {
  RunOptions o;
  o.run_dir = dir;
  return o;
}

// The model tensors of a checkpoint (training state under "optim." left out).
std::map<std::string, std::vector<float>> weights_of(const fs::path& ckpt, const std::string& prefix = "") {
  std::map<std::string, std::vector<float>> out;
  for (const auto& [name, t] : read_safetensors(ckpt).tensors)
    if (name.rfind(prefix, 0) == 0 && (!prefix.empty() || name.rfind("optim.", 0) != 0)) {
      const ag::Tensor x = nn::to_tensor(t);
      out.emplace(name.substr(prefix.size()), std::vector<float>(x.data(), x.data() + x.numel()));
    }
  return out;
}

}  // namespace

TEST(MeanTeacher, TheRampRisesToTheWeight) {
  EXPECT_NEAR(consistency_ramp(2.0, 0, 100), 2.0 * std::exp(-5.0), 1e-12);
  EXPECT_NEAR(consistency_ramp(2.0, 50, 100), 2.0 * std::exp(-1.25), 1e-12);
  EXPECT_EQ(consistency_ramp(2.0, 100, 100), 2.0);
  EXPECT_EQ(consistency_ramp(2.0, 7, 0), 2.0);
  EXPECT_EQ(consistency_ramp(0.0, 7, 100), 0.0);
}

// Weight 0: the same losses and weights as the grasp objective (the teacher draws nothing from the
// run's generator and adds nothing to the step); metrics.csv gains a loss_cons column of zeros.
TEST(MeanTeacher, WithConsistencyWeightZeroItIsSupervisedTrainingBitForBit) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch s("mt_zero");
  run_training(tiny(root, {}), quiet(s / "supervised"));
  run_training(tiny(root, {"train.objective=mean_teacher", "semi.consistency_weight=0"}), quiet(s / "mt"));
  const auto a = metrics_rows(s / "supervised"), b = metrics_rows(s / "mt");
  ASSERT_EQ(a.size(), b.size());
  for (size_t e = 0; e < a.size(); ++e)
    for (size_t k = 3; k <= 7; ++k) EXPECT_EQ(a[e][k], b[e][k]) << "epoch " << e << " column " << k;
  const std::string header = slurp(s / "mt" / "metrics.csv").substr(0, 80);
  EXPECT_NE(header.find("loss_width,loss_cons"), std::string::npos) << header;
  EXPECT_EQ(weights_of(s / "supervised/checkpoints/last.safetensors"), weights_of(s / "mt/checkpoints/last.safetensors"));
}

// A positive weight: a consistency term is logged, the student differs from the supervised run, and
// the checkpoint's teacher is the EMA of the student (decay 0: the student itself after each step).
TEST(MeanTeacher, TheConsistencyTermTrainsTheStudentAndTheTeacherIsItsAverage) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch s("mt_on");
  run_training(tiny(root, {}), quiet(s / "supervised"));
  run_training(tiny(root, {"train.objective=mean_teacher", "semi.rampup_steps=0", "semi.unlabelled_batch=2",
                           "semi.ema_decay=0"}),
               quiet(s / "mt"));
  for (const auto& row : metrics_rows(s / "mt")) {
    const double cons = std::stod(row[8]);
    EXPECT_TRUE(cons > 0 && std::isfinite(cons)) << row[8];
  }
  const auto student = weights_of(s / "mt/checkpoints/last.safetensors");
  EXPECT_NE(student, weights_of(s / "supervised/checkpoints/last.safetensors"));
  const auto teacher = weights_of(s / "mt/checkpoints/last.safetensors", "optim.hook.mean_teacher.");
  ASSERT_EQ(teacher.size(), student.size());
  EXPECT_EQ(teacher, student);  // decay 0 copies the student after every step
  // The weights-only loaders read the student.
  EXPECT_NO_THROW(nn::load_model(s / "mt/checkpoints/best.safetensors"));
}

// Stopped inside an epoch and resumed: the same losses as an uninterrupted run, and the same
// student and teacher at the end.
TEST(MeanTeacher, ResumeInsideAnEpochContinuesStudentTeacherAndStreamExactly) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch s("mt_resume");
  const TrainConfig c = tiny(root, {"train.objective=mean_teacher", "semi.rampup_steps=2", "semi.unlabelled_batch=2",
                                    "train.steps_per_epoch=3"});
  run_training(c, quiet(s / "full"));
  RunOptions mid = quiet(s / "mid");
  std::atomic<bool> stop{false};
  mid.stop = &stop;
  mid.after_step = [&](int epoch, int done) {
    if (epoch == 0 && done == 2) stop = true;
  };
  EXPECT_TRUE(run_training(c, mid).interrupted);
  stop = false;
  mid.resume = true;
  mid.after_step = nullptr;
  EXPECT_FALSE(run_training(c, mid).interrupted);
  EXPECT_EQ(losses_of(s / "mid"), losses_of(s / "full"));
  EXPECT_EQ(weights_of(s / "mid/checkpoints/last.safetensors", "optim.hook.mean_teacher."),
            weights_of(s / "full/checkpoints/last.safetensors", "optim.hook.mean_teacher."));
  EXPECT_EQ(weights_of(s / "mid/checkpoints/last.safetensors"), weights_of(s / "full/checkpoints/last.safetensors"));
}

TEST(MeanTeacher, BadSettingsNameTheirKey) {
  const fs::path root = "/nonexistent";  // parsing and validation only
  auto err = [&](std::vector<std::string> sets) {
    sets.push_back("train.objective=mean_teacher");
    return error_of([&] { tiny(root, sets); });
  };
  EXPECT_NE(err({"semi.confidence=1.5"}).find("key 'semi.confidence': expected a quality threshold in (0, 1)"),
            std::string::npos);
  EXPECT_NE(err({"semi.ema_decay=-0.1"}).find("semi.ema_decay"), std::string::npos);
  EXPECT_NE(err({"semi.unlabelled_batch=0"}).find("semi.unlabelled_batch"), std::string::npos);
  EXPECT_NE(error_of([&] { grasp::testing::tiny_config(root, {"train.objective=mean_teacher"}); })
                .find("key 'data.labels': expected a subset of the training images"),
            std::string::npos);  // tiny_config labels every image
  EXPECT_NE(error_of([&] { grasp::testing::tiny_config(root, {"train.objective=mean_teachr"}); })
                .find("did you mean 'mean_teacher'"),
            std::string::npos);
}

// Every training image labelled by an ids file: no unlabelled pool, said before the first step.
TEST(MeanTeacher, AnEmptyUnlabelledPoolIsRefused) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch s("mt_empty");
  const TrainConfig c = grasp::testing::tiny_config(
      root, {"train.objective=mean_teacher", "data.split=seq:0.1", "data.labels=train:1.0:1", "data.val_fraction=0.2"});
  const std::string e = error_of([&] { run_training(c, quiet(s / "run")); });
  EXPECT_NE(e.find("so the mean teacher has no unlabelled image to learn from"), std::string::npos) << e;
}
