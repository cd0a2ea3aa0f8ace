# Variant fine-tuned from the wider pre-trained net (pretrain-full-wide.yaml), the rest as in voxel-gd+sm-star-pf-b10.yaml:
# Variant with a 10-bin voxel grid instead of 5 (the rest as in voxel-gd+sm-star-pf.yaml):
# Table 1 recipe row: as voxel-gd+sm-star.yaml, fine-tuned from pretrain-full.yaml's net (all 40
# pre-training sequences, 3000 steps) instead of pretrain.yaml's. Never reads ground truth.
#   uv run evstereo train --config configs/table1/voxel-gd+sm-star-pf-b10-wide.yaml --out runs/table1/voxel-gd+sm-star-pf-b10-wide/seed0
row:
  label: "voxel-gd+sm* (full pretrain, 10 bins, wide)"
  recon: voxel
  network: aanet
  losses: gd+sm
  features: modality_specific
  parent: pretrain-full-wide
  seeds: [0]
  about: "voxel-gd+sm* (full pretrain, 10 bins) from `pretrain (full, longer, wide)` (a wider net)"
name: table1-voxel-gd+sm-star-pf-b10-wide
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: voxel
  num_bins: 10
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain-full-wide/seed0/model.safetensors
  split_features: true
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.0
  weight_itn: 0.0
  rho: 1.0
  scales: [1, 2, 4]
optimizer:
  lr: 0.0002
  grad_clip: 10.0
steps: 600
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
