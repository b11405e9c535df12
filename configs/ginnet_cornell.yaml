# GI-NNet on Cornell as in the paper: RGB-D, batch 8, Adam 1e-3, smooth-L1 (Huber), 90/10
# sequential split, reference augmentation (90-degree rotations, zoom 0.5-1). Model selection on a
# validation split drawn from the training ids (train.select_on: test reproduces the reference
# protocol, which selects on the test split).
model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
  dropout: true
  dropout_prob: 0.1
data:
  root: ${GRASP_SHARED_DIR}/data/cornell
  dataset: cornell
  split: seq:0.9
  val_fraction: 0.1
augment: reference
train:
  epochs: 30
  batch_size: 8
  steps_per_epoch: 0
  seed: 123
  early_stopping_patience: 0
  select_on: val
optim:
  name: adam
  lr: 0.001
schedule:
  name: constant
loss:
  kind: smooth_l1
  beta: 1.0
