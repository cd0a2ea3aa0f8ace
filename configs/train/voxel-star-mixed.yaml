# As configs/table1/voxel-star-pf.yaml (all four losses ramped in, the shipped recipe's last
# step; never reads ground truth), continuing configs/train/voxel-gd+sm-star-mixed.yaml.
#   uv run evstereo train --config configs/train/voxel-star-mixed.yaml --out runs/voxel-star-mixed
name: voxel-star-mixed
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  right_input: voxel
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/voxel-gd+sm-star-mixed/model.safetensors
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
