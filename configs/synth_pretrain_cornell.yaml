# Synthetic pretraining for few labels (issue 35): GI-NNet RGB-D, the model of the sweep's ginnet_rgbd
# cells, trained on `grasp synth` scenes, whose labels are free. A sweep's synth_pretrain cells start
# from its weights (model.init_checkpoint) and then train exactly as a ginnet_rgbd cell on the fold's
# labelled images. No real image is seen here, so one pretraining serves every fold and both
# protocols. scripts/sweep_splits.sh makes the scenes (grasp synth --n SYNTH_SCENES --seed 1 in
# OUT/synth/data) and trains this in OUT/synth/pretrain; by hand:
#   build/grasp synth --out runs/synth_scenes --n 1000 --seed 1
#   build/grasp train configs/synth_pretrain_cornell.yaml --set data.root=runs/synth_scenes --out runs/synth_pretrain
# The schedule is a cell's (60 epochs of 20 steps of 8): the pretraining costs one cell. The epoch
# is selected on synthetic validation scenes; the test split is synthetic too (its accuracy says
# how well the synthetic task was learnt, nothing about real images).
model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
  dropout: true
  dropout_prob: 0.1
data:
  root: ../runs/synth_scenes
  dataset: synthetic
  split: seq:0.95
  val_fraction: 0.05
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
  early_stopping_patience: 0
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
