# The few-label recipe measured best so far (docs/results/cornell75_sweep, README "Training with few
# labels"): GI-NNet RGB-D trained on its labelled images only, 60 epochs of 20 steps, nothing selected
# (no validation images at 6 labels: the last epoch is kept). Exactly the sweep's ginnet_rgbd cells
# (fold 1 of 5, 10 % of the training side labelled, label seed 1): at 10 % over the 5 folds 48/75
# test images (64.0 %, Wilson 95 % 52.7-73.9 %). For your own folder: data.root, and data.split /
# data.labels as your labels are (e.g. data.split=all, data.labels=all for a folder that is all labelled).
#   build/grasp train configs/few_labels_cornell.yaml --out runs/few_labels_cornell
model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
  dropout: true
  dropout_prob: 0.1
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
