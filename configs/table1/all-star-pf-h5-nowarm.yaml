# Table 1 recipe ablation: as all-star-pf-h5.yaml (FireNet after 5 earlier windows, all four
# losses ramped in over 100 steps) but straight from pretrain-full.yaml's net, features split
# there, without the L_gd + L_sm warm-up. Never reads ground truth.
#   uv run evstereo train --config configs/table1/all-star-pf-h5-nowarm.yaml --out runs/table1/all-star-pf-h5-nowarm/seed0
row:
  label: "all* (full pretrain, 5-window history, no warm-up)"
  recon: firenet
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: pretrain-full
  seeds: [0]
  about: "recipe ablation: all* (full pretrain, 5-window history) straight from `pretrain (full, longer)` (features split there), without the L_gd + L_sm warm-up; L_cc and L_itn ramped in over 100 steps as in the recipe"
name: table1-all-star-pf-h5-nowarm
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
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain-full/seed0/model.safetensors
  split_features: true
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
