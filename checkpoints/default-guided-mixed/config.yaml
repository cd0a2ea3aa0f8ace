data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  generator: natural
  generator_fraction: 0.5
  generator_val_samples: 0
  right_input: recon
  left_frame: sharp
  recon: firenet
  recon_pretrained: true
  recon_weights: src/evstereo/weights/stereo-default.recon.safetensors
  recon_trainable: true
  num_bins: 5
  window_ms: 50.0
  recon_history: 5
  loss_recon: null
  loss_recon_history: 0
  crop:
  - 96
  - 128
  batch_size: 4
  workers: 0
  sequences: null
  frames: null
  val_max_samples: 16
name: default-guided-mixed
mode: self_supervised
model:
  name: aanet
  max_disp_px: 48
  feature_sharing: modality_specific
  left_modality:
    kind: image
    channels: 1
  right_modality:
    kind: recon
    channels: 1
  scales:
  - 4
  - 8
  - 16
  stem_width: 16
  widths:
  - 24
  - 32
  - 48
  feature_width: 32
  res_blocks: 1
  correlation: normalized
  temperature_init: 10.0
  refinement_scales:
  - 2
  refinement_width: 16
  aanet:
    num_fusions: 3
    num_deformable: 1
    blocks_per_fusion: 1
    deformable_groups: 2
    deformable_dilation: 2
  deeppruner:
    mode: best
    patchmatch_samples: 12
    patchmatch_iterations: 2
    propagation_filter: 3
    pruned_samples: 7
    range_width: 32
    aggregation_width: 32
  options: {}
init_from:
  path: src/evstereo/weights/stereo-default.safetensors
  split_features: false
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  rho: 1.0
  threshold_px: 2.0
  scales:
  - 1
  - 2
  - 4
  gradient_form: magnitude
  smoothness_normalisation: mean
  use_occlusion_mask: true
  mirror_cross_pairs: true
  ramp_start_step: 0
  ramp_steps: 100
  ssim_window: 11
  ssim_sigma: 1.5
  weights: {}
supervised:
  pyramid_weights: null
  beta: 1.0
optimizer:
  lr: 0.0001
  betas:
  - 0.9
  - 0.999
  weight_decay: 0.0
  schedule: constant
  warmup_steps: 0
  min_lr_ratio: 0.0
  step_size: 1000
  gamma: 0.5
  grad_clip: 10.0
  recon_lr: 0.0001
steps: 250
checkpoint_every: 50
eval_every: 50
log_every: 10
seed: 0
device: cpu
threads: 2
out_dir: runs/default-guided-mixed
log_dir: null
tensorboard: false
progress: false
find_unused_parameters: true
row: null
guidance:
  strength: 3.0
  width: 2.0
