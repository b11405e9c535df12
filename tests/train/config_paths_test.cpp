// Config files run from any folder: relative paths resolve against the file, --set values against the
// working directory, ${VAR} expands, the written config loads back from its own folder, and every
// missing path is named with its key before anything is written.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "common/check.h"
#include "support/error_of.h"
#include "support/scratch.h"
#include "train/config.h"

namespace grasp::train {
namespace {

namespace fs = std::filesystem;
using testing::error_of;
using testing::Scratch;

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

TEST(ConfigPathRules, RelativePathsInTheFileAreRelativeToItsFolderSetValuesToTheWorkingDirectory) {
  Scratch s("cfg_paths");
  const std::string absolute = (s / "elsewhere/extra").string();  // an absolute path stays as written
  write(s / "project/configs/run.yaml",
        "model: {arch: rginnet, input_channels: 3, vqvae_checkpoint: ../runs/vq/best.safetensors}\n"
        "data: {root: ../data/images, unlabelled_roots: [../more, '" + absolute + "']}\n");
  const TrainConfig c = load_config(s / "project/configs/run.yaml");
  EXPECT_EQ(c.model.vqvae_checkpoint, (s / "project/runs/vq/best.safetensors").string());
  EXPECT_EQ(c.data.root, (s / "project/data/images").string());
  EXPECT_EQ(c.data.unlabelled_roots, (std::vector<std::string>{(s / "project/more").string(), absolute}));
  const TrainConfig set = load_config(s / "project/configs/run.yaml", {"data.root=local/images"});
  EXPECT_EQ(set.data.root, "local/images");  // a command-line value: the working directory's
}

// The working directory for one scope (a user's shell in another folder); restored after.
class ScopedCwd {
 public:
  explicit ScopedCwd(const fs::path& dir) : old_(fs::current_path()) { fs::current_path(dir); }
  ~ScopedCwd() { fs::current_path(old_); }

 private:
  fs::path old_;
};

TEST(ConfigPathRules, TheConfigWrittenIntoARunFolderLoadsBackToTheSamePaths) {
  Scratch s("cfg_written");
  const ScopedCwd here(s.dir);  // relative names, as a user in a checkout gives them
  ::setenv("GRASP_SHARED_DIR", (s / "shared").c_str(), 1);
  write("configs/run.yaml", "model: {arch: ginnet, init_checkpoint: ../models/g.safetensors}\n"
                            "data: {root: '${GRASP_SHARED_DIR}/data/cornell'}\n");
  const TrainConfig c = load_config("configs/run.yaml");
  EXPECT_EQ(c.data.root, (s / "shared/data/cornell").string());
  EXPECT_EQ(c.init.checkpoint, "models/g.safetensors");
  const fs::path run = "runs/deep/run1";
  const std::string text = to_yaml(c, run);
  EXPECT_NE(text.find("root: ${GRASP_SHARED_DIR}/data/cornell"), std::string::npos) << text;
  EXPECT_NE(text.find("init_checkpoint: ../../../models/g.safetensors"), std::string::npos) << text;
  write(run / "config.yaml", text);
  EXPECT_EQ(to_yaml(load_config(run / "config.yaml")), to_yaml(c));
  // The run folder renamed (its paths are relative to it, not to where the run was started): still right.
  fs::rename("runs", "old_runs");
  EXPECT_EQ(load_config("old_runs/deep/run1/config.yaml").init.checkpoint, "models/g.safetensors");
  ::unsetenv("GRASP_SHARED_DIR");
}

TEST(ConfigPathRules, SetErrorsBlameTheSetOptionAndSuggestTheKey) {
  const std::string key = error_of([] { parse_config("data: {root: x}\n", "cfg.yaml", {"train.epoch=3"}); });
  EXPECT_EQ(key, "--set 'train.epoch=3': unknown key 'train.epoch' (did you mean 'train.epochs'?)");
  const std::string section = error_of([] { parse_config("data: {root: x}\n", "cfg.yaml", {"trian.epochs=3"}); });
  EXPECT_EQ(section, "--set 'trian.epochs=3': unknown section 'trian' (did you mean 'train'?)");
  const std::string type = error_of([] { parse_config("data: {root: x}\n", "cfg.yaml", {"train.epochs=many"}); });
  EXPECT_EQ(type, "--set 'train.epochs=many': key 'train.epochs': expected an integer, got 'many'");
  const std::string choice = error_of([] { parse_config("data: {root: x}\n", "cfg.yaml", {"train.objective=grsp"}); });
  EXPECT_NE(choice.find("--set 'train.objective=grsp'"), std::string::npos) << choice;
  EXPECT_NE(choice.find("(did you mean 'grasp'?)"), std::string::npos) << choice;
  // The file's own typos name the file and the line, with the suggestion.
  const std::string file = error_of([] { parse_config("data: {root: x}\ntrain:\n  epochs: 3\n  batchsize: 4\n", "cfg.yaml"); });
  EXPECT_EQ(file, "cfg.yaml:4: unknown key 'train.batchsize' (did you mean 'train.batch_size'?)");
  // Nothing close: the known keys are listed instead.
  const std::string far = error_of([] { parse_config("data: {root: x}\ntrain: {learning_rate: 3}\n", "cfg.yaml"); });
  EXPECT_NE(far.find("(known: "), std::string::npos) << far;
}

TEST(ConfigPathRules, CheckPathsNamesEveryMissingPathWithItsKey) {
  Scratch s("cfg_check");
  fs::create_directories(s / "data/cornell");
  const TrainConfig ok = parse_config("data: {root: " + (s / "data/cornell").string() + "}\n", "ok.yaml");
  EXPECT_NO_THROW(check_paths(ok));
  const TrainConfig bad = parse_config("model: {arch: rginnet, input_channels: 3, vqvae_checkpoint: " +
                                           (s / "vq.safetensors").string() + "}\ndata: {root: " +
                                           (s / "data/cornel").string() + "}\n",
                                       "bad.yaml");
  const std::string e = error_of([&] { check_paths(bad); });
  EXPECT_EQ(e.rfind("bad.yaml: 2 paths are wrong: ", 0), 0u) << e;
  EXPECT_NE(e.find("key 'data.root': " + (s / "data/cornel").string() + " does not exist (did you mean '" +
                   (s / "data/cornell").string() + "'?)"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("key 'model.vqvae_checkpoint': "), std::string::npos) << e;
  EXPECT_NE(e.find("train one first"), std::string::npos) << e;
  std::ofstream(s / "file.txt") << "x";
  const TrainConfig file_root = parse_config("data: {root: " + (s / "file.txt").string() + "}\n", "f.yaml");
  EXPECT_NE(error_of([&] { check_paths(file_root); }).find("is a file, expected a dataset folder"), std::string::npos);
}

// The FILE of an ids:FILE split or label spec is a path like the others: relative to the config's
// folder (a --set one to the working directory), written portable into a run folder, and checked.
TEST(ConfigPathRules, IdsFilesOfSplitAndLabelSpecsFollowThePathRules) {
  Scratch s("cfg_ids");
  write(s / "project/configs/ids/test.txt", "test pcd0100\n");
  write(s / "project/configs/ids/labelled.txt", "labelled pcd0101\n");
  fs::create_directories(s / "project/data");
  write(s / "project/configs/run.yaml",
        "data: {root: ../data, split: 'ids:ids/test.txt', labels: 'ids:ids/labelled.txt'}\n");
  const TrainConfig c = load_config(s / "project/configs/run.yaml");
  EXPECT_EQ(c.data.split, "ids:" + (s / "project/configs/ids/test.txt").string());
  EXPECT_EQ(c.data.labels, "ids:" + (s / "project/configs/ids/labelled.txt").string());
  EXPECT_NO_THROW(check_paths(c));
  // Written into a run folder elsewhere and read back from there: the same files.
  const fs::path run = s / "runs/r1";
  write(run / "config.yaml", to_yaml(c, run));
  const TrainConfig back = load_config(run / "config.yaml");
  EXPECT_EQ(fs::weakly_canonical(back.data.split.substr(4)), fs::weakly_canonical(c.data.split.substr(4)));
  EXPECT_EQ(fs::weakly_canonical(back.data.labels.substr(4)), fs::weakly_canonical(c.data.labels.substr(4)));
  // --set: the working directory's; a missing file is named with its key before anything runs.
  const TrainConfig set = load_config(s / "project/configs/run.yaml", {"data.split=ids:nowhere/ids.txt"});
  EXPECT_EQ(set.data.split, "ids:nowhere/ids.txt");
  EXPECT_NE(error_of([&] { check_paths(set); }).find("key 'data.split': ids file nowhere/ids.txt does not exist"),
            std::string::npos);
  // Other specs are not paths.
  const TrainConfig plain = load_config(s / "project/configs/run.yaml", {"data.split=fold:1/5:1", "data.labels=train:0.1:1"});
  EXPECT_EQ(plain.data.split, "fold:1/5:1");
  EXPECT_EQ(plain.data.labels, "train:0.1:1");
}

}  // namespace
}  // namespace grasp::train
