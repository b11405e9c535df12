# The VQ-VAE of RGI-NNet (REFERENCE.md §3: N = 512 codes of D = 64, beta 0.25, EMA decay 0.99,
# eps 1e-5), pretrained on unlabelled Cornell RGB crops: the same 224 x 224 crop and
# normalisation (RGB / 255 minus the crop mean) as the RGB channels of GI-NNet's input.
# Which images: data.unlabelled (default: every image of data.root but the test split of
# data.split, so the test images stay unseen; data.unlabelled_include_test: true reproduces the
# original, which pretrained on them too, and labels every output "reference protocol"), plus
# every image of data.unlabelled_roots. The images are unlabelled, so augmentation is free:
# rotations, shifts, flips, brightness/contrast. Selected on the validation reconstruction MSE
# (a tenth of those images); curves.png shows the MSE, the PSNR and the codebook's use.
# Dead-code restart is on: with the reference's N(0, 1) codebook every encoder output picks the
# same code and the codebook collapses (30 steps on fold 1/5: 1 code in use, validation PSNR
# 18.5 dB without restarts; 133 codes, 24.4 dB with them, threshold 1: `grasp train
# configs/vqvae_cornell.yaml --set train.epochs=3 --set train.steps_per_epoch=10
# [--set vqvae.restart_dead_codes=false]`).
model:
  arch: vqvae
  input_channels: 3
data:
  root: ${GRASP_SHARED_DIR}/data/cornell
  dataset: cornell
  split: fold:1/5:1
  val_fraction: 0.1
augment:
  preset: none
  rotate_deg: 15
  translate_px: 20
  flip: true
  brightness: 0.1
  contrast: 0.1
vqvae:
  num_hiddens: 128
  num_residual_hiddens: 32
  num_residual_layers: 2
  embedding_dim: 64
  num_embeddings: 512
  commitment_cost: 0.25
  decay: 0.99
  epsilon: 0.00001
  restart_dead_codes: true
  dead_code_threshold: 1.0
train:
  epochs: 60
  batch_size: 8
  steps_per_epoch: 20
  seed: 11
optim:
  name: adam
  lr: 0.001
schedule:
  name: cosine
  min_lr: 0.00005
