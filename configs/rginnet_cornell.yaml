# RGI-NNet (REFERENCE.md §3.3): the frozen encoder, pre-VQ conv and codebook of a VQ-VAE pretrained
# on unlabelled RGB (configs/vqvae_cornell.yaml), a decoder re-initialised as the paper says
# (model.decoder_init: vqvae fine-tunes the pretrained one instead, the other original script), and
# a 3-channel GI-NNet on the decoder's output; the grasp loss only.
# Labels: data.labels train:F:SEED keeps floor(F x training images) drawn by a seeded shuffle (the
# same images for every method and nested across fractions). Model selection: none. At 6 labelled
# images a validation set would be one image whose hit or miss picks the epoch, and it would cost a
# sixth of the labels, so every run keeps the last epoch of a fixed schedule (val_fraction 0; the
# label of test_eval says so). The loss, targets and augmentation are configs/ginnet_cornell75.yaml's.
# scripts/sweep_splits.sh trains this config (and GI-NNet RGB / RGB-D with the same images) at
# every fraction, with the VQ-VAE it pretrains on the training side of the same test split.
model:
  arch: rginnet
  input_channels: 3
  channel_size: 32
  dropout: true
  dropout_prob: 0.1
  vqvae_checkpoint: ../runs/vqvae_cornell/checkpoints/best.safetensors
  decoder_init: reinit
data:
  root: ${GRASP_SHARED_DIR}/data/cornell
  dataset: cornell
  split: fold:1/5:1
  labels: train:0.1:1
  val_fraction: 0
  target_quality: box
  target_width_scale: 150
augment:
  preset: none
  rotate_deg: 15
  translate_px: 20
  flip: true
  brightness: 0.1
  contrast: 0.1
train:
  epochs: 60
  batch_size: 8
  steps_per_epoch: 20
  seed: 1
optim:
  name: adam
  lr: 0.001
schedule:
  name: cosine
  min_lr: 0.00002
loss:
  kind: smooth_l1
  beta: 1.0
  grasp_pixel_weight: 5
  angle_width_on_grasps: true
