# GI-NNet (RGB-D) trained only on the 75 Cornell images in ../shared/data/cornell, for
# models/ginnet_cornell75.safetensors and its cross-validation (scripts/cross_validate.sh sets
# data.split=fold:K/5:1 per fold; the committed model uses data.split=all: every image trains,
# a tenth drawn from them validates). With 54 training images per fold the augmentation is
# stronger than the reference's (90-degree rotations and zoom): also any rotation up to 15 degrees,
# shifts, flips and brightness/contrast, all of which the rectangles follow. A cosine schedule over
# 50 x 25 steps (1250 steps, 10,000 augmented samples); the best epoch is the one with the highest
# validation accuracy, ties broken by the lower validation loss; early stopping after 15 epochs
# without such an improvement.
model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
  dropout: true
  dropout_prob: 0.1
data:
  root: ../shared/data/cornell
  dataset: cornell
  split: fold:1/5:1
  val_fraction: 0.1
augment:
  preset: reference
  rotate_deg: 15
  translate_px: 20
  flip: true
  brightness: 0.1
  contrast: 0.1
train:
  epochs: 50
  batch_size: 8
  steps_per_epoch: 25
  seed: 7
  early_stopping_patience: 15
  select_on: val
optim:
  name: adam
  lr: 0.001
schedule:
  name: cosine
  min_lr: 0.00002
loss:
  kind: smooth_l1
  beta: 1.0
