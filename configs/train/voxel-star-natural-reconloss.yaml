# configs/train/voxel-star-natural.yaml with the losses' right view reconstructed by FireNet
# (data.loss_recon, as in configs/train/voxel-gd+sm-star-natural-reconloss.yaml, its parent):
# all four losses ramped in; L_cc and L_itn still run the net on the voxel grid.
#   uv run evstereo train --config configs/train/voxel-star-natural-reconloss.yaml --out runs/voxel-star-natural-reconloss
name: voxel-star-natural-reconloss
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  right_input: voxel
  num_bins: 5
  window_ms: 50.0
  loss_recon: firenet
  loss_recon_history: 5
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/voxel-gd+sm-star-natural-reconloss/model.safetensors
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
