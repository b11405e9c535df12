// The RGI-NNet workflow end to end on synthetic scenes: VQ-VAE pretraining, RGI-NNet through the
// frozen VQ-VAE, grasp reconstruct and bad inputs (the sweep over them: tests/cli/sweep_folds_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/safetensors.h"
#include "support/cli_run.h"
#include "support/run_dir.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::testing;
namespace fs = std::filesystem;

namespace {

const char* kVqvae =
    "model: {arch: vqvae, input_channels: 3}\n"
    "data: {root: DATA, dataset: synthetic, split: 'fold:1/4', output_size: 64, val_fraction: 0.2}\n"
    "augment: {preset: none}\n"
    "train: {epochs: 4, batch_size: 2, steps_per_epoch: 6, seed: 3, threads: 1}\n"
    "vqvae: {num_hiddens: 16, num_residual_hiddens: 4, embedding_dim: 8, num_embeddings: 16,"
    " restart_dead_codes: true, dead_code_threshold: 1}\n";

const char* kRginnet =
    "model: {arch: rginnet, input_channels: 3, channel_size: 8, vqvae_checkpoint: VQ}\n"
    "data: {root: DATA, dataset: synthetic, split: 'fold:1/4', labels: 'train:0.5:1', val_fraction: 0,"
    " output_size: 64}\n"
    "augment: {preset: none}\n"
    "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 1, threads: 1}\n"
    "vqvae: {num_hiddens: 16, num_residual_hiddens: 4, embedding_dim: 8, num_embeddings: 16}\n";

std::string with(std::string text, const std::string& key, const std::string& value) {
  for (size_t at; (at = text.find(key)) != std::string::npos;) text.replace(at, key.size(), value);
  return text;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// Synthetic scenes (Cornell layout) and the two configs, once per test.
struct Workspace {
  Scratch s;
  fs::path data, vq_cfg, rg_cfg;
  explicit Workspace(const std::string& tag) : s(tag) {
    data = s.dir / "data";
    EXPECT_EQ(run_grasp(s, "synth --out " + data.string() + " --n 12 --seed 5").code, 0);
    vq_cfg = s.dir / "vqvae.yaml";
    rg_cfg = s.dir / "rginnet.yaml";
    write(vq_cfg, with(kVqvae, "DATA", data.string()));
    write(rg_cfg, with(with(kRginnet, "DATA", data.string()), "VQ", (s.dir / "vq/checkpoints/best.safetensors").string()));
  }
  CliRun grasp(const std::string& args) const { return run_grasp(s, args); }
};

double column(const fs::path& run, const std::string& name, size_t row) {
  const std::string csv = slurp(run / "metrics.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  size_t col = 0;
  for (size_t at = 0, next; (next = header.find(',', at)) != std::string::npos || at < header.size(); at = next + 1) {
    const std::string cell = header.substr(at, next == std::string::npos ? std::string::npos : next - at);
    if (cell == name) break;
    ++col;
    if (next == std::string::npos) break;
  }
  const auto rows = metrics_rows(run);
  EXPECT_LT(row, rows.size());
  EXPECT_LT(col, rows.at(row).size()) << name << " not in " << header;
  return std::stod(rows.at(row).at(col));
}

}  // namespace

TEST(RginnetWorkflow, VqvaeLearnsToReconstructAndResumesExactly) {
  Workspace w("vqvae_train");
  const auto run = w.s.dir / "vq";
  const CliRun r = w.grasp("train " + w.vq_cfg.string() + " --out " + run.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("validation PSNR"), std::string::npos) << r.out;
  const std::string header = slurp(run / "metrics.csv").substr(0, slurp(run / "metrics.csv").find('\n'));
  EXPECT_EQ(header,
            "epoch,step,lr,loss,recon_mse,commitment,perplexity,restarted_codes,val_mse,val_psnr,val_perplexity,"
            "codes_in_use,dead_codes,images_per_s,seconds");
  // Reconstruction error falls (measured: validation MSE 0.0554 -> 0.0484 over the 4 epochs, training
  // MSE 0.0533 -> 0.045 over the last two; batches of 2 are noisy, so the last two epochs are averaged).
  EXPECT_LT(column(run, "val_mse", 3), 0.95 * column(run, "val_mse", 0));
  EXPECT_LT((column(run, "recon_mse", 2) + column(run, "recon_mse", 3)) / 2, 0.95 * column(run, "recon_mse", 0));
  EXPECT_NEAR(column(run, "val_psnr", 3), 10 * std::log10(1 / column(run, "val_mse", 3)), 3.0)
      << "PSNR is the mean of per-image PSNRs, near that of the mean MSE";
  EXPECT_GT(column(run, "codes_in_use", 3), 1) << "dead-code restarts keep more than one code in use";
  for (const char* f : {"checkpoints/best.safetensors", "curves.png", "test_eval.md", "test_eval.json", "test_sheet.jpg"})
    EXPECT_TRUE(fs::exists(run / f)) << f;
  EXPECT_NE(slurp(run / "test_eval.md").find("PSNR"), std::string::npos);
  // The unlabelled images are the training side of the split: no test id among train or val ids.
  const std::string split = slurp(run / "split.txt");
  for (size_t at = 0; (at = split.find("\ntest ", at)) != std::string::npos; ++at) {
    const std::string id = split.substr(at + 6, split.find('\n', at + 1) - at - 6);
    EXPECT_EQ(split.find("train " + id + "\n"), std::string::npos) << id;
    EXPECT_EQ(slurp(run / "val_ids.txt").find(id), std::string::npos) << id;
  }
  EXPECT_EQ(slurp(run / "train.log").find("reference protocol"), std::string::npos);

  // Resume from an epoch boundary equals the uninterrupted run.
  const auto part = w.s.dir / "vq_part";
  ASSERT_EQ(w.grasp("train " + w.vq_cfg.string() + " --out " + part.string() + " --quiet --set train.epochs=2").code, 0);
  ASSERT_EQ(w.grasp("train " + w.vq_cfg.string() + " --resume " + part.string() + " --quiet").code, 0);
  EXPECT_EQ(losses_of(part), losses_of(run));

  // grasp reconstruct on the test split: the sheet, and the mean PSNR the run reported.
  const CliRun rec = w.grasp("reconstruct --checkpoint " + (run / "checkpoints/best.safetensors").string() + " --data " +
                             w.data.string() + " --split fold:1/4 --size 64 --out " + (w.s.dir / "rec.png").string() +
                             " --json " + (w.s.dir / "rec.json").string());
  ASSERT_EQ(rec.code, 0) << rec.err;
  EXPECT_TRUE(fs::file_size(w.s.dir / "rec.png") > 1000);
  const std::string json = slurp(w.s.dir / "rec.json"), test_json = slurp(run / "test_eval.json");
  auto mean_psnr = [](const std::string& j) {
    const size_t at = j.find("\"mean_psnr\":");
    return std::stod(j.substr(at + 12));
  };
  EXPECT_NEAR(mean_psnr(json), mean_psnr(test_json), 1e-6);
  EXPECT_EQ(json.find("\"images\": 3"), json.find("\"images\"")) << json;

  // The original's protocol (the test images pretrain too) is labelled so.
  const auto leak = w.s.dir / "vq_leak";
  const CliRun l = w.grasp("train " + w.vq_cfg.string() + " --out " + leak.string() +
                           " --quiet --set train.epochs=1 --set data.unlabelled_include_test=true");
  ASSERT_EQ(l.code, 0) << l.err;
  EXPECT_NE(slurp(leak / "train.log").find("reference protocol: the VQ-VAE trains on the TEST images too"),
            std::string::npos);
  EXPECT_NE(l.err.find("reference protocol"), std::string::npos);

  // An RGI-NNet through that VQ-VAE is told, once, that its test images were seen; through the
  // honest one (the training side only) it is not.
  const auto through = [&](const fs::path& vq, const std::string& tag) {
    return w.grasp("train " + w.rg_cfg.string() + " --out " + (w.s.dir / tag).string() + " --quiet --set train.epochs=1" +
                   " --set model.vqvae_checkpoint=" + (vq / "checkpoints/best.safetensors").string());
  };
  const CliRun seen = through(leak, "rg_leak"), unseen = through(run, "rg_honest");
  ASSERT_EQ(seen.code, 0) << seen.err;
  ASSERT_EQ(unseen.code, 0) << unseen.err;
  const std::string warning = "train: warning: the VQ-VAE " + (leak / "checkpoints/best.safetensors").string() +
                              " was pretrained on 3 of this run's 3 test images (its data.split 'fold:1/4', test "
                              "images included): they are not unseen";
  EXPECT_NE(seen.err.find(warning), std::string::npos) << seen.err;
  EXPECT_EQ(unseen.err.find("warning"), std::string::npos) << unseen.err;
}

TEST(RginnetWorkflow, RginnetTrainsThroughTheFrozenVqvaeAndIsSelfContained) {
  Workspace w("rginnet_train");
  ASSERT_EQ(w.grasp("train " + w.vq_cfg.string() + " --out " + (w.s.dir / "vq").string() +
                    " --quiet --set train.epochs=1")
                .code,
            0);
  const auto run = w.s.dir / "rg";
  const CliRun r = w.grasp("train " + w.rg_cfg.string() + " --out " + run.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  const SafeTensorsFile vq = read_safetensors(w.s.dir / "vq/checkpoints/best.safetensors");
  const SafeTensorsFile rg = read_safetensors(run / "checkpoints/last.safetensors");
  // Frozen: the encoder, pre-VQ conv and codebook are bit-identical to the VQ-VAE's after training.
  int frozen = 0, decoder_differs = 0;
  for (const auto& [name, t] : vq.tensors) {
    if (name.rfind("optim.", 0) == 0) continue;
    const std::string key = "vqvae." + name;
    ASSERT_TRUE(rg.contains(key)) << key;
    const bool same = rg.at(key).bytes == t.bytes;
    if (name.rfind("_decoder.", 0) == 0) {
      decoder_differs += !same;
    } else {
      EXPECT_TRUE(same) << key << " changed";
      ++frozen;
    }
  }
  EXPECT_GE(frozen, 10);
  EXPECT_GT(decoder_differs, 0) << "the decoder is re-initialised and trained";
  for (const auto& [name, t] : rg.tensors)
    EXPECT_FALSE(name.rfind("optim.vqvae._encoder", 0) == 0 || name.rfind("optim.vqvae._pre_vq_conv", 0) == 0)
        << "frozen parameter in the optimizer: " << name;
  // split.txt records the labelled images: floor(0.5 x 9 training images) = 4.
  const std::string split = slurp(run / "split.txt");
  size_t labelled = 0;
  for (size_t at = 0; (at = split.find("\nlabelled ", at)) != std::string::npos; ++at) ++labelled;
  EXPECT_EQ(labelled, 4u) << split;
  // Self-contained: grasp eval works on the checkpoint alone, once the VQ-VAE file is gone.
  fs::remove_all(w.s.dir / "vq");
  const CliRun e = w.grasp("eval --checkpoint " + (run / "checkpoints/best.safetensors").string() + " --data " +
                           w.data.string() + " --split fold:1/4");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("| 3 |"), std::string::npos) << e.out;
  const std::string ckpt = (run / "checkpoints/best.safetensors").string();
  // grasp info describes the checkpoint's model: the frozen VQ-VAE parts counted apart.
  const CliRun info = w.grasp("info --checkpoint " + ckpt + " --input-size 64");
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("\nrginnet: input [1, 3, 64, 64]"), std::string::npos) << info.out;  // after the metadata
  EXPECT_NE(info.out.find("frozen parameters: "), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("(frozen)"), std::string::npos) << info.out;
  // An RGB-only model predicts without a depth image; planning the 3-D grasp still needs one.
  std::string rgb;
  for (const auto& f : fs::recursive_directory_iterator(w.data))
    if (rgb.empty() && f.path().string().size() > 5 && f.path().string().rfind("r.png") == f.path().string().size() - 5)
      rgb = f.path().string();
  ASSERT_FALSE(rgb.empty());
  const CliRun p = w.grasp("predict --checkpoint " + ckpt + " --rgb " + rgb + " --json " + (w.s.dir / "p.json").string());
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(slurp(w.s.dir / "p.json").find("\"depth\": null"), std::string::npos);
  EXPECT_NE(slurp(w.s.dir / "p.json").find("\"arch\": \"rginnet\""), std::string::npos);
  const CliRun plan = w.grasp("predict --checkpoint " + ckpt + " --rgb " + rgb + " --camera c.yaml --robot r.yaml");
  EXPECT_NE(plan.code, 0);
  EXPECT_NE(plan.err.find("planning the 3-D grasp needs --depth"), std::string::npos) << plan.err;
  // grasp forward on the checkpoint: [1, 3, 64, 64] in, four [1, 64, 64] maps out.
  SafeTensorsFile in;
  const std::vector<float> zeros(3 * 64 * 64, 0.f);
  in.tensors.emplace("input", StoredTensor::from_f32({1, 3, 64, 64}, zeros.data()));
  write_safetensors(w.s.dir / "x.safetensors", in);
  const CliRun f = w.grasp("forward --checkpoint " + ckpt + " --input " + (w.s.dir / "x.safetensors").string() +
                           " --out " + (w.s.dir / "y.safetensors").string());
  ASSERT_EQ(f.code, 0) << f.err;
  const SafeTensorsFile y = read_safetensors(w.s.dir / "y.safetensors");
  for (const char* k : {"pos", "cos", "sin", "width"}) {
    ASSERT_TRUE(y.contains(k)) << k;
    EXPECT_EQ(y.at(k).shape, (std::vector<int64_t>{1, 64, 64})) << k;
  }
  // grasp export --weights: the model without optimizer state, the same outputs.
  const fs::path weights = w.s.dir / "weights.safetensors";
  const CliRun x = w.grasp("export --checkpoint " + ckpt + " --weights " + weights.string());
  ASSERT_EQ(x.code, 0) << x.err;
  const SafeTensorsFile exported = read_safetensors(weights), full = read_safetensors(ckpt);
  size_t model_tensors = 0;
  for (const auto& [name, t] : full.tensors) {
    if (name.rfind("optim.", 0) == 0) {
      EXPECT_FALSE(exported.contains(name)) << name;
    } else {
      ++model_tensors;
      ASSERT_TRUE(exported.contains(name)) << name;
      EXPECT_EQ(exported.at(name).bytes, t.bytes) << name;
    }
  }
  EXPECT_EQ(exported.tensors.size(), model_tensors);
  EXPECT_LT(model_tensors, full.tensors.size()) << "the checkpoint had optimizer state to drop";
  EXPECT_EQ(exported.metadata.count("generator"), 0u);
  ASSERT_EQ(w.grasp("forward --checkpoint " + weights.string() + " --input " + (w.s.dir / "x.safetensors").string() +
                    " --out " + (w.s.dir / "y2.safetensors").string())
                .code,
            0);
  const SafeTensorsFile y2 = read_safetensors(w.s.dir / "y2.safetensors");
  for (const char* k : {"pos", "cos", "sin", "width"}) EXPECT_EQ(y2.at(k).bytes, y.at(k).bytes) << k;
  const CliRun bad = w.grasp("export --checkpoint " + (w.s.dir / "x.safetensors").string() + " --weights " +
                             (w.s.dir / "w2.safetensors").string());
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("expected a checkpoint written by grasp train"), std::string::npos) << bad.err;
}

TEST(RginnetWorkflow, BadInputsFailWithOneLineNamingTheKeyOrFile) {
  Workspace w("rginnet_bad");
  auto fails_with = [&](const std::string& sets, const std::string& expected) {
    const CliRun r = w.grasp("train " + w.rg_cfg.string() + " --out " + (w.s.dir / "bad").string() + " --quiet " + sets);
    EXPECT_NE(r.code, 0) << sets;
    EXPECT_NE(r.err.find(expected), std::string::npos) << sets << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  };
  fails_with("--set model.vqvae_checkpoint=", "model.vqvae_checkpoint");
  fails_with("", "does not exist");  // the VQ-VAE was never trained
  ASSERT_EQ(w.grasp("train " + w.vq_cfg.string() + " --out " + (w.s.dir / "vq").string() +
                    " --quiet --set train.epochs=1 --set train.steps_per_epoch=1")
                .code,
            0);
  fails_with("--set vqvae.embedding_dim=16", "embedding_dim (D) 8 (config: 16)");
  fails_with("--set vqvae.num_embeddings=32", "num_embeddings (N) 16 (config: 32)");
  // A grasp model is not a VQ-VAE.
  const CliRun gi = w.grasp("train " + w.rg_cfg.string() + " --out " + (w.s.dir / "gi").string() +
                            " --quiet --set model.arch=ginnet --set train.epochs=1");
  ASSERT_EQ(gi.code, 0) << gi.err;
  fails_with("--set model.vqvae_checkpoint=" + (w.s.dir / "gi/checkpoints/best.safetensors").string(),
             "expected a VQ-VAE checkpoint (model.arch vqvae), got a 'ginnet' checkpoint");
  fails_with("--set data.labels=train:0:1", "label spec \"train:0:1\": expected all, seq:F, shuffle:F:SEED, train:F:SEED or ids:FILE with F a fraction in (0, 1]");
  fails_with("--set data.labels=train:1.5:1", "label spec \"train:1.5:1\"");
  fails_with("--set data.labels=train:0.05:1", "leaves no labelled image");
}

// models/vqvae_cornell75.safetensors reproduces its recorded reconstruction of the 75 images
// (models/vqvae_cornell75_reconstruct.json, written by the same command).
TEST(RginnetWorkflow, CommittedVqvaeModelReproducesItsRecordedReconstruction) {
  GRASP_SHARED_FILE(data, "data/cornell");
  const fs::path model = fs::path(GRASP_SOURCE_DIR) / "models/vqvae_cornell75.safetensors";
  const fs::path recorded = fs::path(GRASP_SOURCE_DIR) / "models/vqvae_cornell75_reconstruct.json";
  Scratch s("vqvae75");
  const fs::path json = s.dir / "rec.json";
  const CliRun r = run_grasp(s, "reconstruct --checkpoint " + model.string() + " --data " + data.string() +
                                    " --split all --json " + json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json mine = nlohmann::json::parse(slurp(json)), ref = nlohmann::json::parse(slurp(recorded));
  EXPECT_EQ(mine["images"], 75);
  EXPECT_NEAR(mine["mean_psnr"].get<double>(), ref["mean_psnr"].get<double>(), 1e-3);
  EXPECT_GT(mine["mean_psnr"].get<double>(), 30.0) << "the 75 images it trained on reconstruct well";
}
