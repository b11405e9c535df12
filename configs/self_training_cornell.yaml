# Self-training (train.objective self_training, src/train/self_training_objective.cpp) on 10 % of the
# Cornell labels: the teacher, a model trained on the same labelled images (configs/few_labels_cornell.yaml,
# run first), gives each unlabelled training image of the split its confident grasps (quality > 0.5, at
# most 3) as rectangles; the student, a new GI-NNet RGB-D, trains on the labelled and pseudo-labelled
# images alike (pseudo-labelled ones weighted 0.5). Measured on fold 1 of 5 (the sweep's
# k1_f0.1_self_training_s1): 4/15 test images against its teacher's 11/15 -- it hurt there: 36 of the
# 75 rectangles the teacher gave its 49 unlabelled images fail the rectangle metric against their real
# labels (scripts/label_agreement.py, docs/few_labels.md). Not recommended until the other folds say
# otherwise.
#   build/grasp train configs/few_labels_cornell.yaml --out runs/few_labels_cornell
#   build/grasp train configs/self_training_cornell.yaml --out runs/self_training_cornell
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
  objective: self_training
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
  teacher_checkpoint: ../runs/few_labels_cornell/checkpoints/best.safetensors
  confidence: 0.5
  pseudo_top_k: 3
  pseudo_weight: 0.5
