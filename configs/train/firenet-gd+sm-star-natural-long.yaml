# The recipe of the shipped `default` (Table 1's "all* (full pretrain, 5-window history, FireNet
# longer, fine-tuned throughout)"), first stage, on the 9000-step natural-pair backbone that ships
# as `pretrain-gray` (configs/train/pretrain-natural-long.yaml) instead of the synth-pretrain one:
# L_gd + L_sm, features split per modality, FireNet (trained longer, frozen here) after 5 windows.
# Never reads ground truth.
#   uv run evstereo train --config configs/train/firenet-gd+sm-star-natural-long.yaml --out runs/firenet-gd+sm-star-natural-long
name: firenet-gd+sm-star-natural-long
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
  path: runs/pretrain-natural-long/model.safetensors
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
