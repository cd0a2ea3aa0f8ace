# Table 1 diagnostic: pretrain-full.yaml with a wider net (stem 24, widths 32/48/64, features
# 48, two residual blocks; about twice the compute): does capacity move the event-input bound?
#   uv run evstereo train --config configs/table1/pretrain-full-wide.yaml --out runs/table1/pretrain-full-wide/seed0
row:
  label: "pretrain (full, longer, wide)"
  recon: gray
  network: aanet
  losses: supervised
  features: shared
  parent: null
  seeds: [0]
  about: "extra: `pretrain (full, longer)` with a wider net (stem 24, widths 32/48/64, features 48, two residual blocks)"
name: table1-pretrain-full-wide
mode: supervised
data:
  train_dir: data/synth-pretrain
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: gray
  crop: [96, 128]
  batch_size: 4
  workers: 0
model:
  name: aanet
  max_disp_px: 48
  feature_sharing: shared
  left_modality: {kind: image, channels: 1}
  right_modality: {kind: image, channels: 1}
  scales: [4, 8, 16]
  stem_width: 24
  widths: [32, 48, 64]
  feature_width: 48
  res_blocks: 2
  correlation: normalized
  temperature_init: 10.0
  refinement_scales: [2]
  refinement_width: 16
  aanet: {num_fusions: 3, num_deformable: 1, blocks_per_fusion: 1, deformable_groups: 2,
    deformable_dilation: 2}
optimizer:
  lr: 0.001
  schedule: cosine
  warmup_steps: 50
  grad_clip: 10.0
steps: 3000
checkpoint_every: 100
eval_every: 250
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
