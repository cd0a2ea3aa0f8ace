# Second stage of configs/train/firenet-gd+sm-star-natural-long.yaml: all four losses ramped in,
# FireNet fine-tuned together with the net (as the shipped `default`'s recipe). Never reads
# ground truth.
#   uv run evstereo train --config configs/train/firenet-all-star-natural-long.yaml --out runs/firenet-all-star-natural-long
name: firenet-all-star-natural-long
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
  recon_trainable: true
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/firenet-gd+sm-star-natural-long/model.safetensors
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
  recon_lr: 0.0001
steps: 250
checkpoint_every: 50
eval_every: 50
log_every: 10
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
