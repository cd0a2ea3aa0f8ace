# Table 1 row 'all* (E2VID)': as all-star.yaml with the shipped E2VID reconstruction as the right
# input, from the final weights of the gd+sm-star-e2vid run.
#   uv run evstereo train --config configs/table1/all-star-e2vid.yaml --out runs/table1/all-star-e2vid/seed0
row:
  label: "all* (E2VID)"
  recon: e2vid
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: gd+sm-star-e2vid
  seeds: [0]
  about: "E2VID + AANet, all four losses, features per modality (warm start from gd+sm* (E2VID))"
name: table1-all-star-e2vid
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: recon
  recon: e2vid
  recon_pretrained: true
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/gd+sm-star-e2vid/seed0/model.safetensors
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
