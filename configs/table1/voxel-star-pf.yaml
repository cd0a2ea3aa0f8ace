# Table 1 recipe row: as voxel-star.yaml, fine-tuned from pretrain-full.yaml's net (all 40
# pre-training sequences, 3000 steps) instead of pretrain.yaml's. Never reads ground truth.
#   uv run evstereo train --config configs/table1/voxel-star-pf.yaml --out runs/table1/voxel-star-pf/seed0
row:
  label: "voxel* (full pretrain)"
  recon: voxel
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: voxel-gd+sm-star-pf
  seeds: [0, 1, 2]
  paper_row: "all*"
  about: "voxel* from voxel-gd+sm* (full pretrain)"
  why:
    agrees: "L_cc (the two views' disparities must agree after warping) and L_itn (the two modalities of one view must give zero disparity) constrain the event branch where L_gd has no edge to match, as the paper finds for its reconstruction rows; the paper has no voxel-grid row to compare with."
    undecided: "L_cc and L_itn ran 250 steps from gd+sm*'s weights; at that length their effect is inside the seed spread, so this table cannot say whether they help on this input."
    disagrees: "L_cc and L_itn pulled this input's net away from its warm-up: the ramp or their weights do not suit this front end at the CPU scale."
name: table1-voxel-star-pf
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: voxel
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/voxel-gd+sm-star-pf/seed0/model.safetensors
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
