# Table 1 row 'voxel*': the right voxel grid fed straight to the stereo net, all four
# self-supervised losses, features per modality. Warm start: the final weights of the
# 'voxel-gd+sm*' run (its L_gd + L_sm warm-up), then L_cc and L_itn ramped in from 0 to the paper's
# weights over 100 steps. Never reads ground truth for training.
#   uv run evstereo train --config configs/table1/voxel-star.yaml --out runs/table1/voxel-star/seed0
row:
  label: "voxel*"
  recon: voxel
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: voxel-gd+sm-star
  seeds: [0, 1]
  about: "voxel grid fed directly + AANet, all four losses (warm start from voxel-gd+sm*)"
name: table1-voxel-star
mode: self_supervised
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
  path: runs/table1/voxel-gd+sm-star/seed0/model.safetensors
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
