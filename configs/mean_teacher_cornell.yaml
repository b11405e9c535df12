# GI-NNet (RGB-D) on 10 % of the Cornell labels with the equivariant mean teacher on the rest
# (train.objective mean_teacher, src/train/mean_teacher_objective.h): each step adds to the labelled
# batch's grasp loss the consistency between the student's maps of a transformed view of 4
# unlabelled crops and the EMA teacher's maps of the plain crops moved by the same transform (the
# grasp maps' transformation law: quality and width move with the image, cos 2θ / sin 2θ rotate by
# twice the angle, a mirror negates sin 2θ), where the teacher's quality is above 0.5. The model
# kept is the student (validated, checkpointed, tested); the teacher is training state.
# The loss, targets and augmentation are those of configs/ginnet_cornell75.yaml. Not yet measured:
# scripts/sweep_splits.sh ... --methods mean_teacher runs it on the sweep's folds beside the others.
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
  objective: mean_teacher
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
semi:
  ema_decay: 0.99
  consistency_weight: 1.0
  rampup_steps: 200
  unlabelled_batch: 4
  confidence: 0.5
  rotate_deg: 30
  translate_px: 16
  scale_min: 0.9
  scale_max: 1.1
  flip: true
  brightness: 0.1
  contrast: 0.2
