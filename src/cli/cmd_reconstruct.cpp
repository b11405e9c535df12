// `grasp reconstruct --checkpoint VQVAE --data DIR --split S --out sheet.jpg [--json F]`: how well a VQ-VAE reconstructs a split.
#include <cstdio>
#include <fstream>

#include "cli/command.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "data/open_dataset.h"
#include "data/split.h"
#include "eval/reconstruct.h"
#include "eval/visualize.h"
#include "nn/checkpoint.h"

namespace {

struct ReconstructArgs {
  std::string checkpoint, data, dataset = "auto", split = "all", out, json;
  int size = 224, batch = 8;
};

int run_reconstruct(const ReconstructArgs& a) {
  using namespace grasp;
  auto vqvae = nn::load_vqvae(a.checkpoint);
  data::DatasetSpec spec;
  spec.root = a.data;
  spec.kind = a.dataset;
  const auto dataset = data::open_dataset(spec);
  const data::Split split = data::make_split(dataset->ids(), a.split);
  GRASP_CHECK(!split.test.empty(), "--split ", a.split, ": expected at least one test image among ", dataset->size(),
              ", got none");
  GRASP_CHECK(a.size % 4 == 0 && a.size >= 8, "--size: expected a multiple of 4 (at least 8), got ", a.size);
  eval::ReconstructionSheet sheet;
  const auto r = eval::evaluate_reconstruction(
      *vqvae, *dataset, split.test, a.size, a.batch,
      [&](const eval::ReconstructedImage& im, const cv::Mat& in, const cv::Mat& out) {
        sheet.add(in, out, im);
        std::fprintf(stderr, "  %s: PSNR %.2f dB\n", im.id.c_str(), im.psnr);
      });
  if (!a.out.empty()) eval::write_image(a.out, sheet.render(std::filesystem::path(a.checkpoint).filename().string() + " on " + a.split));
  if (!a.json.empty()) {
    const std::string text = eval::reconstruction_json(r, a.checkpoint, a.split);
    write_file_atomic(a.json, text.data(), text.size());
  }
  std::fputs(eval::reconstruction_table(r, std::filesystem::path(a.checkpoint).filename().string(), a.split).c_str(), stdout);
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"reconstruct", "VQ-VAE reconstructions of a dataset split: PSNR per image and mean, a contact sheet",
     [](CLI::App& sub) {
       auto a = std::make_shared<ReconstructArgs>();
       sub.add_option("--checkpoint", a->checkpoint, "VQ-VAE checkpoint (grasp train with model.arch vqvae)")->required();
       sub.add_option("--data", a->data, "Dataset folder")->required();
       sub.add_option("--dataset", a->dataset, "cornell | synthetic | jacquard | auto");
       sub.add_option("--split", a->split, "Split spec; its test images are reconstructed (default all)");
       sub.add_option("--out", a->out, "Contact sheet of input | reconstruction pairs (.jpg or .png)");
       sub.add_option("--json", a->json, "Per-image MSE and PSNR as JSON");
       sub.add_option("--size", a->size, "Crop size (default 224)");
       sub.add_option("--batch", a->batch, "Images per forward pass (default 8)");
       return [a] { return run_reconstruct(*a); };
     }});

}  // namespace
