# Table 1 row as upper-recon-pf-h5.yaml.
# With FireNet trained about 8x longer (configs/recon/train-firenet-long.yaml, read from
# runs/recon-firenet-long/model.safetensors through data.recon_weights) instead of the shipped one.
#   uv run evstereo train --config configs/table1/upper-recon-pf-h5-fl.yaml --out runs/table1/upper-recon-pf-h5-fl/seed0
row:
  label: "upper (FireNet input, full pretrain, 5-window history, FireNet longer)"
  recon: firenet
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain-full
  seeds: [0]
  about: "diagnostic: upper (FireNet input, full pretrain, 5-window history) with FireNet trained about 8x longer (`configs/recon/train-firenet-long.yaml`, `data.recon_weights`) instead of the shipped one"
name: table1-upper-recon-pf-h5-fl
mode: supervised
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
optimizer:
  lr: 0.0003
  schedule: cosine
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
