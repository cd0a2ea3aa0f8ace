# Table 1 row 'gd+sm*': FireNet reconstruction of the right voxel grid (shipped recon-firenet
# weights, run without gradients) + AANet (CPU size), self-supervised L_gd + L_sm only, features
# split per modality from the pre-trained shared net. Never reads ground truth for training.
#   uv run evstereo train --config configs/table1/gd+sm-star.yaml --out runs/table1/gd+sm-star/seed0
row:
  label: "gd+sm*"
  recon: firenet
  network: aanet
  losses: gd+sm
  features: modality_specific
  parent: pretrain
  seeds: [0, 1]
  about: "FireNet + AANet, self-supervised L_gd + L_sm, features split per modality"
name: table1-gd+sm-star
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: recon
  recon: firenet
  recon_pretrained: true
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain/seed0/model.safetensors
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
steps: 500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
