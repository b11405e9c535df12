// The VQ-VAE's shape and quantiser settings (REFERENCE.md §3.1), shared by the VQ-VAE, RGI-NNet and their configs.
#pragma once

namespace grasp::nn {

// Letters: K = codebook size (num_embeddings), D = code dimension (embedding_dim), M = N * H/4 * W/4.
struct VQVAEConfig {
  int in_channels = 3;  // RGB only in the reference
  int num_hiddens = 128;
  int num_residual_hiddens = 32;
  int num_residual_layers = 2;
  int embedding_dim = 64;    // D
  int num_embeddings = 512;  // K
  float commitment_cost = 0.25f;
  float decay = 0.99f;     // EMA decay of cluster sizes and code sums
  float epsilon = 1e-5f;   // Laplace smoothing of cluster sizes
  float data_variance = 1.f;  // reconstruction MSE is divided by it in VQVAE::loss
};

}  // namespace grasp::nn
