model:
  arch: ginnet
  input_channels: 4
  channel_size: 32
  dropout: true
  dropout_prob: 0.100000001
  vqvae_checkpoint: ../../../../../runs/vqvae_cornell/checkpoints/best.safetensors
  decoder_init: reinit
  init_checkpoint: ""
  init_reinit:
    []
  init_freeze:
    []
data:
  root: ${GRASP_SHARED_DIR}/data/cornell
  dataset: cornell
  split: fold:1/5:1
  labels: train:0.1:1
  val_fraction: 0
  val_seed: 7
  jacquard_depth: perfect
  min_valid_depth: 0.01
  output_size: 224
  target_quality: box
  target_width_scale: 150
  unlabelled: ""
  unlabelled_include_test: false
  unlabelled_roots:
    []
augment:
  rotate90: false
  zoom_min: 1
  zoom_max: 1
  rotate_deg: 15
  translate_px: 20
  flip: true
  brightness: 0.10000000000000001
  contrast: 0.10000000000000001
train:
  objective: mean_teacher
  epochs: 60
  batch_size: 8
  steps_per_epoch: 20
  seed: 1
  early_stopping_patience: 0
  select_on: val
  select_metric: accuracy
  val_every: 1
  max_val_images: 0
  threads: 1
  on_nonfinite: stop
  max_nonfinite_in_a_row: 5
  sync_batchnorm: false
  precision: fp32
optim:
  name: adam
  lr: 0.00100000005
  beta1: 0.899999976
  beta2: 0.999000013
  eps: 9.99999994e-09
  momentum: 0.899999976
  weight_decay: 0
schedule:
  name: cosine
  step_epochs: 10
  gamma: 0.100000001
  min_lr: 1.99999995e-05
  warmup_epochs: 0
loss:
  kind: smooth_l1
  beta: 1
  grasp_pixel_weight: 5
  angle_width_on_grasps: true
eval:
  iou_threshold: 0.25
  top_k: 1
vqvae:
  num_hiddens: 128
  num_residual_hiddens: 32
  num_residual_layers: 2
  embedding_dim: 64
  num_embeddings: 512
  commitment_cost: 0.25
  decay: 0.99000001
  epsilon: 9.99999975e-06
  restart_dead_codes: false
  dead_code_threshold: 0.001
semi:
  ema_decay: 0.98999999999999999
  consistency_weight: 1
  rampup_steps: 200
  unlabelled_batch: 4
  confidence: 0.5
  rotate_deg: 30
  translate_px: 16
  scale_min: 0.90000000000000002
  scale_max: 1.1000000000000001
  flip: true
  brightness: 0.10000000000000001
  contrast: 0.20000000000000001
