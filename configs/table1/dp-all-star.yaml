# Table 1 row 'all* (DeepPruner)': as all-star.yaml (all four losses, L_cc and L_itn ramped in over
# 100 steps, features per modality) from the final weights of the dp-gd+sm-star run.
#   uv run evstereo train --config configs/table1/dp-all-star.yaml --out runs/table1/dp-all-star/seed0
row:
  label: "all* (DeepPruner)"
  recon: firenet
  network: deeppruner
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: dp-gd+sm-star
  seeds: [0]
  about: "FireNet + DeepPruner, all four losses, features per modality (warm start from gd+sm* (DeepPruner))"
name: table1-dp-all-star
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
  path: runs/table1/dp-gd+sm-star/seed0/model.safetensors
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
