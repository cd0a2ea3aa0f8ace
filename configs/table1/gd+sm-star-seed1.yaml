# Table 1 row as gd+sm-star.yaml with seed 1 (data order, crops, initialisation of new layers):
# a second seed for the spread of the headline rows.
#   uv run evstereo train --config configs/table1/gd+sm-star-seed1.yaml --out runs/table1/gd+sm-star-seed1
name: table1-gd+sm-star-seed1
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
  path: runs/table1/pretrain/model.safetensors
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
seed: 1
device: cpu
threads: 1
tensorboard: false
progress: false
