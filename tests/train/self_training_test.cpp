// The self-training objective: the unlabelled training images carry exactly the teacher's confident
// grasps as labels (the labelled ones their own), the student trains on both and says so in split.txt
// and train.log, a resume continues exactly (the teacher relabels identically), and bad settings are
// one-line errors naming their key.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <sstream>

#include "data/split.h"
#include "eval/framing.h"
#include "eval/pseudo_label.h"
#include "nn/serialize.h"
#include "support/error_of.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "support/tiny_config.h"
#include "train/objective.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;
using grasp::testing::error_of;
using grasp::testing::losses_of;
using grasp::testing::slurp;
namespace fs = std::filesystem;

namespace {

// The committed 75-image GI-NNet as the teacher (its grasps on Cornell images are mostly confident).
const fs::path kTeacher = fs::path(GRASP_SOURCE_DIR) / "models" / "ginnet_cornell75.safetensors";

TrainConfig tiny(const fs::path& root, std::vector<std::string> sets) {
  sets.insert(sets.begin(), {"train.objective=self_training", "data.labels=train:0.1:1", "data.val_fraction=0",
                             "semi.teacher_checkpoint=" + kTeacher.string(), "semi.confidence=0.5"});
  return grasp::testing::tiny_config(root, sets);
}

// split.txt's lines that start with `kind` ("train", "labelled").
size_t lines_of(const fs::path& run, const std::string& kind) {
  std::stringstream in(slurp(run / "split.txt"));
  size_t n = 0;
  for (std::string line; std::getline(in, line);) n += line.rfind(kind + " ", 0) == 0;
  return n;
}

}  // namespace

TEST(SelfTraining, UnlabelledImagesCarryTheTeachersGraspsAndLabelledOnesTheirOwn) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const TrainConfig cfg = tiny(root, {});
  const auto objective = make_objective(cfg);
  const auto dataset = objective->open_data();
  const auto plain = data::open_dataset([&] {
    data::DatasetSpec s;
    s.root = root;
    return s;
  }());
  const data::Split split = objective->split(*dataset);
  const std::vector<size_t> labelled = objective->training_images(*dataset, split);
  const std::vector<size_t> pseudo = objective->more_training_images(*dataset, split);
  ASSERT_EQ(labelled.size(), 7u);  // 10 % of fold 1/75's 74 training images
  EXPECT_GT(pseudo.size(), 40u);   // most of the 67 others get a grasp above 0.5
  EXPECT_LE(pseudo.size(), 67u);
  const auto teacher = nn::load_model(kTeacher);
  teacher->eval();
  eval::PseudoLabelOptions o;
  o.framing = eval::parse_framing("center", 224);
  o.detect.detect.peaks.num_peaks = 3;
  o.detect.detect.peaks.threshold_abs = 0.5;
  for (size_t i : labelled) {
    EXPECT_EQ(dataset->rects(i).size(), plain->rects(i).size()) << dataset->id(i);
    EXPECT_TRUE(std::find(pseudo.begin(), pseudo.end(), i) == pseudo.end()) << dataset->id(i);
  }
  for (size_t k = 0; k < pseudo.size(); k += 9) {  // a sample of them: the teacher's grasps, exactly
    const size_t i = pseudo[k];
    const auto images = dataset->images(i);
    const std::vector<GraspRect> expected = eval::pseudo_label_image(*teacher, images->rgb, images->depth, o);
    const std::vector<GraspRect>& got = dataset->rects(i);
    ASSERT_EQ(got.size(), expected.size()) << dataset->id(i);
    ASSERT_LE(got.size(), 3u);
    for (size_t r = 0; r < got.size(); ++r)
      for (size_t v = 0; v < 4; ++v) {
        EXPECT_EQ(got[r].pts[v].r, expected[r].pts[v].r);
        EXPECT_EQ(got[r].pts[v].c, expected[r].pts[v].c);
      }
    const std::vector<GraspRect>& own = plain->rects(i);
    const bool same_as_own = own.size() == got.size() && std::equal(own.begin(), own.end(), got.begin(), [](const auto& x, const auto& y) {
      return x.pts[0].r == y.pts[0].r && x.pts[0].c == y.pts[0].c;
    });
    EXPECT_FALSE(same_as_own) << dataset->id(i) << ": still its own labels";
  }
  for (size_t i : split.test) EXPECT_EQ(dataset->rects(i).size(), plain->rects(i).size()) << "test image relabelled";
}

TEST(SelfTraining, TrainsOnLabelledAndPseudoLabelledImagesAndResumesExactly) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("self-training");
  RunOptions straight;
  straight.run_dir = tmp.dir / "straight";
  run_training(tiny(root, {}), straight);
  const size_t train = lines_of(straight.run_dir, "train"), labelled = lines_of(straight.run_dir, "labelled");
  EXPECT_EQ(labelled, 7u);
  EXPECT_GT(train, labelled + 40);  // the pseudo-labelled images train too
  const std::string log = slurp(straight.run_dir / "train.log");
  EXPECT_NE(log.find("self-training: " + std::to_string(train - labelled) + " of 67 unlabelled images pseudo-labelled by "),
            std::string::npos)
      << log;
  EXPECT_NE(slurp(straight.run_dir / "config.yaml").find("pseudo_weight: 0.5"), std::string::npos);

  RunOptions part;
  part.run_dir = tmp.dir / "part";
  run_training(tiny(root, {"train.epochs=1"}), part);
  part.resume = true;
  run_training(tiny(root, {}), part);
  EXPECT_EQ(losses_of(part.run_dir), losses_of(straight.run_dir));

  // The pseudo-labelled images' weight is in the loss: another weight, other losses.
  RunOptions other;
  other.run_dir = tmp.dir / "weight";
  run_training(tiny(root, {"semi.pseudo_weight=2"}), other);
  EXPECT_NE(losses_of(other.run_dir), losses_of(straight.run_dir));
}

TEST(SelfTraining, BadSettingsNameTheirKey) {
  GRASP_SHARED_FILE(root, "data/cornell");
  EXPECT_NE(error_of([&] { tiny(root, {"semi.teacher_checkpoint="}); }).find("semi.teacher_checkpoint"), std::string::npos);
  EXPECT_NE(error_of([&] { tiny(root, {"data.labels=all"}); }).find("data.labels"), std::string::npos);
  EXPECT_NE(error_of([&] { tiny(root, {"semi.pseudo_weight=0"}); }).find("semi.pseudo_weight"), std::string::npos);
  EXPECT_NE(error_of([&] { tiny(root, {"semi.pseudo_top_k=0"}); }).find("semi.pseudo_top_k"), std::string::npos);
  EXPECT_NE(error_of([&] { tiny(root, {"semi.pseudo_min_distance=112"}); })
                .find("key 'semi.pseudo_min_distance': expected at least 1 px and less than half of data.output_size"),
            std::string::npos);
  const fs::path vqvae = fs::path(GRASP_SOURCE_DIR) / "models" / "vqvae_cornell75.safetensors";
  const std::string not_grasp = error_of([&] { make_objective(tiny(root, {"semi.teacher_checkpoint=" + vqvae.string()}))->open_data(); });
  EXPECT_NE(not_grasp.find("key 'semi.teacher_checkpoint': "), std::string::npos) << not_grasp;
  EXPECT_NE(not_grasp.find("is a VQ-VAE"), std::string::npos) << not_grasp;
  const std::string missing = error_of([&] { check_paths(tiny(root, {"semi.teacher_checkpoint=/nonexistent/t.safetensors"})); });
  EXPECT_NE(missing.find("key 'semi.teacher_checkpoint': /nonexistent/t.safetensors does not exist"), std::string::npos) << missing;
}
