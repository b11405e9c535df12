// The two tiny configs of the sweep tests (synthetic scenes at 64 px: a VQ-VAE, an RGI-NNet cell that
// the sweep turns into each method), with DATA standing for the scenes' folder.
#pragma once
#include <string>

namespace grasp::testing {

inline const char* kTinySweepVqvae =
    "model: {arch: vqvae, input_channels: 3}\n"
    "data: {root: DATA, dataset: synthetic, split: 'fold:1/4', output_size: 64, val_fraction: 0.2}\n"
    "augment: {preset: none}\n"
    "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 3, threads: 1}\n"
    "vqvae: {num_hiddens: 16, num_residual_hiddens: 4, embedding_dim: 8, num_embeddings: 16}\n";

// The sweep sets model.arch, model.input_channels, model.vqvae_checkpoint and the split per cell.
inline const char* kTinySweepCell =
    "model: {arch: rginnet, input_channels: 3, channel_size: 4, vqvae_checkpoint: set-per-cell}\n"
    "data: {root: DATA, dataset: synthetic, split: 'fold:1/4', output_size: 64}\n"
    "augment: {preset: none}\n"
    "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 1, threads: 1}\n"
    "vqvae: {num_hiddens: 16, num_residual_hiddens: 4, embedding_dim: 8, num_embeddings: 16}\n";

// The synth_pretrain cells' pretraining (--synth-config): the cells' GI-NNet RGB-D on the sweep's own
// scenes (it sets data.root), tested on a quarter of them.
inline const char* kTinySweepSynth =
    "model: {arch: ginnet, input_channels: 4, channel_size: 4}\n"
    "data: {root: DATA, dataset: synthetic, split: 'seq:0.75', output_size: 64, val_fraction: 0.25}\n"
    "augment: {preset: none}\n"
    "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 1, threads: 1}\n";

// `text` with every DATA replaced by `data`.
inline std::string with_data(std::string text, const std::string& data) {
  for (size_t at; (at = text.find("DATA")) != std::string::npos;) text.replace(at, 4, data);
  return text;
}

}  // namespace grasp::testing
