# GI-NNet on Jacquard (whole 1024x1024 image resized to 224, perfect depth).
model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
data:
  root: ${GRASP_SHARED_DIR}/data/jacquard
  dataset: jacquard
  split: seq:0.9
  jacquard_depth: perfect
augment: reference
train:
  epochs: 30
  batch_size: 8
  seed: 123
optim:
  name: adam
  lr: 0.001
