# Table 1 diagnostic row 'upper (voxel input, longer)': as upper-voxel.yaml for 1500 steps
# instead of 500: does the input-limited bound move with more supervised training?
#   uv run evstereo train --config configs/table1/upper-voxel-long.yaml --out runs/table1/upper-voxel-long/seed0
row:
  label: "upper (voxel input, longer)"
  recon: voxel
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain
  seeds: [0]
  about: "diagnostic: upper (voxel input) for 1500 steps instead of 500"
name: table1-upper-voxel-long
mode: supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: voxel
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain/seed0/model.safetensors
  split_features: true
optimizer:
  lr: 0.0003
  schedule: cosine
  grad_clip: 10.0
steps: 1500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
