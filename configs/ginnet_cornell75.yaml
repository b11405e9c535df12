# GI-NNet (RGB-D) trained only on the 75 Cornell images in ../shared/data/cornell, for
# models/ginnet_cornell75.safetensors and its cross-validation (scripts/cross_validate.sh sets
# data.split=fold:K/N:1 per fold; the committed model uses data.split=all: every image trains,
# a tenth drawn from them validates).
# Two departures from the reference's loss and targets make a few hundred steps enough to learn
# grasps instead of the background (8-image overfit probe: 0/8 after 300 steps with the
# reference loss, 6/8 after 50 with these): cos/sin/width are learned only inside grasp regions
# (loss.angle_width_on_grasps), grasp pixels weigh 5x in the quality term
# (loss.grasp_pixel_weight), and the width map is normalised by the 150 px that post-processing
# multiplies by (the reference trains /112: REFERENCE.md known bug 4).
# Augmentation: rotations up to 15 degrees, shifts up to 20 px, flips and brightness/contrast,
# all of which the rectangles follow, but not the reference's quarter turns and zoom (with the
# first, 480-step schedule they kept the angle from being learned: fold 1 of 3, 8/25 with them
# added to these, lowest validation loss 0.38; 10/25 and 0.10 with these alone).
# A cosine schedule over 150 x 20 steps (at most 3,000 steps, 24,000 samples); the best epoch is
# the one with the highest validation accuracy, ties broken by the lower validation loss; early
# stopping after 30 epochs without such an improvement. 3-fold cross-validation
# (scripts/cross_validate.sh configs/ginnet_cornell75.yaml runs/cv_long 3): 16/25, 20/25, 22/25
# held out (77.3 % +- 12.2 %), against 10/25, 12/25, 7/25 with 24 x 20 steps and patience 8.
model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
  dropout: true
  dropout_prob: 0.1
data:
  root: ${GRASP_SHARED_DIR}/data/cornell
  dataset: cornell
  split: fold:1/3:1
  val_fraction: 0.1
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
  epochs: 150
  batch_size: 8
  steps_per_epoch: 20
  seed: 7
  early_stopping_patience: 30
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
  grasp_pixel_weight: 5
  angle_width_on_grasps: true
