# Table 1 row as gd+sm-star-pf-h5.yaml.
# With FireNet trained about 8x longer (configs/recon/train-firenet-long.yaml, read from
# runs/recon-firenet-long/model.safetensors through data.recon_weights) instead of the shipped one.
#   uv run evstereo train --config configs/table1/gd+sm-star-pf-h5-fl.yaml --out runs/table1/gd+sm-star-pf-h5-fl/seed0
row:
  label: "gd+sm* (full pretrain, 5-window history, FireNet longer)"
  recon: firenet
  network: aanet
  losses: gd+sm
  features: modality_specific
  parent: pretrain-full
  seeds: [0, 1, 2]
  about: "gd+sm* (full pretrain, 5-window history) with FireNet trained about 8x longer (`configs/recon/train-firenet-long.yaml`, `data.recon_weights`) instead of the shipped one"
name: table1-gd+sm-star-pf-h5-fl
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
  recon_history: 5
  recon_weights: runs/recon-firenet-long/model.safetensors
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain-full/seed0/model.safetensors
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
