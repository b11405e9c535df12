// RGI-NNet: freezing the VQ-VAE front end, decoder re-initialisation and pretrained-weight loading.
#include "nn/models/rginnet.h"

#include "common/check.h"
#include "common/safetensors.h"
#include "nn/init.h"
#include "nn/serialize.h"

namespace grasp::nn {

namespace {
ModelConfig ginnet_config(ModelConfig c) {
  c.arch = "ginnet";
  return c;
}
}  // namespace

RGINNet::RGINNet(ModelConfig c, RGINNetOptions o) : GraspModel("RGINNet", std::move(c)), options(std::move(o)) {
  GRASP_CHECK(config.input_channels == options.vqvae.in_channels, "RGINNet: the input is the ", options.vqvae.in_channels,
              "-channel RGB crop, so input_channels must be ", options.vqvae.in_channels, ", got ", config.input_channels);
  vqvae = register_module("vqvae", std::make_shared<VQVAE>(options.vqvae));
  ginnet = register_module("ginnet", std::make_shared<GINNet>(ginnet_config(config)));
  freeze_pretrained_parts();
  if (options.reinit_decoder) reinitialise_decoder();
}

void RGINNet::freeze_pretrained_parts() {
  for (auto& [name, p] : vqvae->encoder->named_parameters()) p.set_requires_grad(false);
  for (auto& [name, p] : vqvae->pre_vq_conv->named_parameters()) p.set_requires_grad(false);
  vqvae->vq->ema_updates_enabled = false;
}

void RGINNet::reinitialise_decoder() {
  vqvae->decoder->apply([](Module& m) {
    if (auto* conv = dynamic_cast<Conv2d*>(&m)) {
      init::normal(conv->weight, 0.f, 1.f);
      if (conv->bias.defined()) init::constant(conv->bias, 0.f);
    }
    if (auto* convt = dynamic_cast<ConvTranspose2d*>(&m)) {
      init::normal(convt->weight, 0.f, 1.f);
      if (convt->bias.defined()) init::constant(convt->bias, 0.f);
    }
  });
}

void RGINNet::load_pretrained_vqvae(const std::filesystem::path& path) {
  try {
    vqvae->load_state_dict(vqvae_state(read_safetensors(path)), /*strict=*/true);
  } catch (const Error& e) {
    GRASP_FAIL(path.string(), ": ", e.what());
  }
  if (options.reinit_decoder) reinitialise_decoder();
}

GraspOutput RGINNet::forward(const Tensor& x) {
  GRASP_CHECK(x.dim() == 4 && x.size(1) == config.input_channels, "RGINNet: input should be [N, ", config.input_channels,
              ", H, W], got ", x.shape());
  vqvae->encoder->eval();  // frozen parts stay in eval mode even when the RGI-NNet trains; the
  vqvae->pre_vq_conv->eval();  // codebook is frozen by ema_updates_enabled = false alone
  const Tensor z = (*vqvae->pre_vq_conv)((*vqvae->encoder)(x));  // [N, D, H/4, W/4], no gradient (frozen)
  const Tensor reconstruction = (*vqvae->decoder)(vqvae->vq->nearest(z));  // [N, 3, H, W]
  return ginnet->forward(reconstruction);
}

}  // namespace grasp::nn
