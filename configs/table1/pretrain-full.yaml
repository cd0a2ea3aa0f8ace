# Table 1 recipe row 'pretrain (full, longer)': as pretrain.yaml on all 40 sequences of the
# synth-pretrain family and for 3000 steps instead of 1500: does a stronger foundation move
# the rows fine-tuned from it (voxel-gd+sm-star-pf.yaml, voxel-star-pf.yaml)?
#   uv run evstereo simulate --config configs/sim/synth-pretrain.yaml --out data/synth-pretrain
#   uv run evstereo train --config configs/table1/pretrain-full.yaml --out runs/table1/pretrain-full/seed0
row:
  label: "pretrain (full, longer)"
  recon: gray
  network: aanet
  losses: supervised
  features: shared
  parent: null
  seeds: [0, 1, 2]
  about: "extra: pre-training on all 40 synth-pretrain sequences for 3000 steps (twice the steps of `pretrain`, on its 15-sequence subset)"
name: table1-pretrain-full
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
  stem_width: 16
  widths: [24, 32, 48]
  feature_width: 32
  res_blocks: 1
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
