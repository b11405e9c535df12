# The demo's embedded default: a small GI-NNet trained for a few minutes on synthetic table-top
# scenes made by `grasp synth` (Cornell file layout). scripts/demo.sh sets data.root.
# The loss and augmentation of configs/ginnet_cornell75.yaml (see there): a few hundred steps learn
# grasp regions, angles and widths instead of the background. 600 steps on 200 scenes (160 train
# and validation, 40 test; `grasp synth --n 200 --seed 1`): 19/40 on the test scenes with seed 1,
# 19, 22 and 17 with seeds 1, 2, 3 (docs/measured.md), whatever the thread count.
model:
  arch: ginnet
  input_channels: 4
  channel_size: 16
data:
  root: ../runs/demo/data
  dataset: synthetic
  split: seq:0.8
  val_fraction: 0.1
  target_width_scale: 150
augment:
  preset: none
  rotate_deg: 15
  translate_px: 20
  flip: true
train:
  epochs: 30
  batch_size: 4
  steps_per_epoch: 20
  seed: 1
  early_stopping_patience: 10
optim:
  name: adam
  lr: 0.001
schedule:
  name: cosine
  min_lr: 0.0001
loss:
  kind: smooth_l1
  grasp_pixel_weight: 5
  angle_width_on_grasps: true
