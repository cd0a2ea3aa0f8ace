# Table 1 recipe row 'voxel* (20 ms window)': as voxel-star.yaml with a 20 ms event window
# instead of 50 ms: during a window the scene moves, so the events' edges are smeared over
# the motion while the left frame is sharp at the window's end; a shorter window has less
# smear and fewer events. Never reads ground truth for training.
#   uv run evstereo train --config configs/table1/voxel-star-w20.yaml --out runs/table1/voxel-star-w20/seed0
row:
  label: "voxel* (20 ms window)"
  recon: voxel
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: voxel-gd+sm-star-w20
  seeds: [0]
  about: "recipe: voxel* with a 20 ms event window (warm start from voxel-gd+sm* (20 ms window))"
name: table1-voxel-star-w20
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: voxel
  num_bins: 5
  window_ms: 20.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/voxel-gd+sm-star-w20/seed0/model.safetensors
  split_features: false
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  rho: 1.0
  scales: [1, 2, 4]
  ramp_start_step: 0
  ramp_steps: 100
optimizer:
  lr: 0.0001
  grad_clip: 10.0
steps: 250
checkpoint_every: 50
eval_every: 50
log_every: 10
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
