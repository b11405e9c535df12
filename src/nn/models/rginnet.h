// RGI-NNet (REFERENCE.md §3.3): a frozen pretrained VQ-VAE encoder + quantiser, a trainable decoder, then GI-NNet.
#pragma once
#include <filesystem>

#include "nn/models/ginnet.h"
#include "nn/models/vqvae.h"

namespace grasp::nn {

struct RGINNetOptions {
  VQVAEConfig vqvae;
  // true: the paper's description and the reference's *not_finetune* script: the decoder is
  // re-initialised (conv/convT weights N(0, 1), biases 0) after the pretrained VQ-VAE is loaded.
  // false: the decoder keeps the pretrained weights and is fine-tuned.
  bool reinit_decoder = true;
};

// Input: the 3-channel normalised RGB crop [N, 3, H, W] (H, W multiples of 4). Forward:
// _encoder -> _pre_vq_conv -> _vq_vae (frozen) -> _decoder (trainable, no reconstruction loss)
// -> GI-NNet(input_channels 3). State-dict keys: "vqvae." + the VQ-VAE tutorial names, "ginnet." +
// the GI-NNet names. The encoder and pre-VQ conv parameters have requires_grad = false and are put
// in eval mode at every forward, whatever train()/eval() was called on the RGI-NNet; the quantiser
// never updates its EMA codebook (ema_updates_enabled = false). Trainable: decoder + GI-NNet
// (879,695 at cs = 32); use trainable_parameters() (nn/info.h) to build an optimizer.
class RGINNet : public GraspModel {
 public:
  explicit RGINNet(ModelConfig c, RGINNetOptions options = {});
  GraspOutput forward(const Tensor& x) override;

  // Loads VQ-VAE weights (keys as the PyTorch VQ-VAE state dict, optionally under "vqvae."; keys
  // under "optim." are ignored) strictly, then re-initialises the decoder if options.reinit_decoder.
  void load_pretrained_vqvae(const std::filesystem::path& path);
  void reinitialise_decoder();  // conv/convT weights N(0, 1), biases 0

  const RGINNetOptions options;
  std::shared_ptr<VQVAE> vqvae;    // "vqvae"
  std::shared_ptr<GINNet> ginnet;  // "ginnet"

 private:
  void freeze_pretrained_parts();
};

}  // namespace grasp::nn
