# configs/train/voxel-gd+sm-star-natural.yaml with the losses' right view reconstructed: the
# net still reads the voxel grid, but L_gd and L_sm compare the left image with the shipped
# FireNet's reconstruction of the same events after 5 earlier windows (data.loss_recon), whose
# gradients line up with the intensity edges at the true shift where the voxel grid's do not
# (docs/results/landscape.md). Nothing of FireNet ships with the net.
#   uv run evstereo train --config configs/train/voxel-gd+sm-star-natural-reconloss.yaml --out runs/voxel-gd+sm-star-natural-reconloss
name: voxel-gd+sm-star-natural-reconloss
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
  path: runs/pretrain-natural/model.safetensors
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
