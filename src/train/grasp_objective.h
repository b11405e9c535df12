// Training a grasp model (GI-NNet, GR-ConvNet, GG-CNN, RGI-NNet through its frozen VQ-VAE): the grasp loss on labelled images.
#pragma once
#include <memory>

#include "nn/models/grasp_model.h"
#include "train/objective.h"

namespace grasp::train {

// metrics.csv columns: loss, loss_pos, loss_cos, loss_sin, loss_width; val_accuracy, val_loss,
// val_images. curves.png: the loss terms with the validation loss (log), and validation accuracy.
const MetricSchema& grasp_metric_schema();

// The model of cfg.model; an rginnet gets the VQ-VAE of model.vqvae_checkpoint (encoder, pre-VQ
// conv and codebook loaded and frozen; the decoder re-initialised or, with decoder_init vqvae,
// loaded). Throws naming the key or file for a missing or wrong checkpoint, or one whose VQ-VAE
// settings differ from the config's vqvae section.
std::shared_ptr<nn::GraspModel> make_grasp_model(const TrainConfig& cfg);

std::unique_ptr<Objective> make_grasp_objective(const TrainConfig& cfg);

}  // namespace grasp::train
