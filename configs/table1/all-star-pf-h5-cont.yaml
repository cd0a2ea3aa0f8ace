# Table 1 recipe row: all* (full pretrain, 5-window history) continued for 250 more steps with
# the FireNet reconstructor frozen: the control of all-star-pf-h5-joint.yaml. Never reads
# ground truth.
#   uv run evstereo train --config configs/table1/all-star-pf-h5-cont.yaml --out runs/table1/all-star-pf-h5-cont/seed0
row:
  label: "all* (full pretrain, 5-window history, 250 more steps)"
  recon: firenet
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: all-star-pf-h5
  seeds: [0]
  about: "recipe control: all* (full pretrain, 5-window history) continued for 250 more steps, FireNet frozen"
name: table1-all-star-pf-h5-cont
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
  path: runs/table1/all-star-pf-h5/seed0/model.safetensors
  split_features: false
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  rho: 1.0
  scales: [1, 2, 4]
  ramp_start_step: 0
  ramp_steps: 1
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
