# GG-CNN (depth only) on Cornell with the same data protocol; MSE loss as in its paper.
model:
  arch: ggcnn
  input_channels: 1
  channel_size: 32
  dropout: false
data:
  root: ${GRASP_SHARED_DIR}/data/cornell
  dataset: cornell
  split: seq:0.9
augment: reference
train:
  epochs: 30
  batch_size: 8
  seed: 123
optim:
  name: adam
  lr: 0.001
loss:
  kind: mse
