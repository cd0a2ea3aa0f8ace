data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  generator: null
  generator_fraction: 1.0
  generator_val_samples: 0
  right_input: gray
  left_frame: sharp
  recon: firenet
  recon_pretrained: true
  recon_weights: null
  recon_trainable: false
  num_bins: 5
  window_ms: 50.0
  recon_history: 0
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
name: table1-dp-upper
mode: supervised
model:
  name: deeppruner
  max_disp_px: 48
  feature_sharing: shared
  left_modality:
    kind: image
    channels: 1
  right_modality:
    kind: image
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
    num_fusions: 6
    num_deformable: 3
    blocks_per_fusion: 1
    deformable_groups: 2
    deformable_dilation: 2
  deeppruner:
    mode: best
    patchmatch_samples: 8
    patchmatch_iterations: 1
    propagation_filter: 3
    pruned_samples: 5
    range_width: 16
    aggregation_width: 12
  options: {}
init_from:
  path: runs/table1/dp-pretrain/seed2/model.safetensors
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
  gradient_form: magnitude
  smoothness_normalisation: mean
  use_occlusion_mask: true
  mirror_cross_pairs: true
  ramp_start_step: 0
  ramp_steps: 0
  ssim_window: 11
  ssim_sigma: 1.5
  weights: {}
supervised:
  pyramid_weights: null
  beta: 1.0
optimizer:
  lr: 0.0003
  betas:
  - 0.9
  - 0.999
  weight_decay: 0.0
  schedule: cosine
  warmup_steps: 0
  min_lr_ratio: 0.0
  step_size: 1000
  gamma: 0.5
  grad_clip: 10.0
  recon_lr: null
steps: 500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 2
device: cpu
threads: 1
out_dir: runs/table1/dp-upper/seed2
log_dir: null
tensorboard: false
progress: false
find_unused_parameters: true
row:
  label: upper (DeepPruner)
  recon: gray
  network: deeppruner
  losses: supervised
  features: shared
  parent: dp-pretrain
  seeds:
  - 0
  - 1
  - 2
  paper_row: upper
  about: 'upper bound of the DeepPruner rows: gray-gray input, `pretrain (DeepPruner)`
    fine-tuned with ground truth on the target train split'
  why:
    not met: 'The self-supervised rows stop where their losses leave them, not where
      the input does: the upper rows on the event inputs show what supervision reaches
      on the same input, and in the transfer runs (docs/results/transfer.md) all*
      started from the supervised net moved away from the truth. The paper''s nets
      are GPU-scale and trained far longer; ours are CPU-size, a few hundred steps
      per stage.'
    met: The self-supervised losses bring the best event input within the goal of
      this bound.
