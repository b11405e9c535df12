// Pretraining the VQ-VAE on unlabelled RGB crops: reconstruction MSE + beta * commitment, EMA codebook.
#pragma once
#include <memory>

#include "train/objective.h"

namespace grasp::train {

// metrics.csv columns: loss, recon_mse, commitment, perplexity; val_mse, val_psnr, val_perplexity,
// codes_in_use, dead_codes; restarted_codes (dead-code restarts per image of the epoch). curves.png: losses (log), validation PSNR, codebook use.
const MetricSchema& vqvae_metric_schema();

std::unique_ptr<Objective> make_vqvae_objective(const TrainConfig& cfg);

}  // namespace grasp::train
