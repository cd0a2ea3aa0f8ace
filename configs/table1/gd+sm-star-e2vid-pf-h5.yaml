# Table 1 row as gd+sm-star-pf.yaml with E2VID in place of FireNet, the reconstruction run recurrently
# over the 5 windows of 50 ms before each frame's own (data.recon_history: 5) instead of from a
# fresh state on one window. Never reads ground truth.
#   uv run evstereo train --config configs/table1/gd+sm-star-e2vid-pf-h5.yaml --out runs/table1/gd+sm-star-e2vid-pf-h5/seed0
row:
  label: "gd+sm* (E2VID, full pretrain, 5-window history)"
  recon: e2vid
  network: aanet
  losses: gd+sm
  features: modality_specific
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "gd+sm*"
  about: "gd+sm* (E2VID) from `pretrain (full, longer)`, with the E2VID reconstruction run recurrently over the 5 windows of 50 ms before each frame's own (`data.recon_history: 5`) instead of from a fresh state on one window"
  why:
    agrees: "L_gd compares the gradients of the left frame with those of the warped right input and teaches the event branch where edges match, as in the paper; the step is much smaller than the paper's (its L_gd + L_sm rows sit at about a third of its baselines), which we put on the CPU scale: nets of CPU size, 500 steps on 96x128 crops of simple layered scenes."
    undecided: "At this scale L_gd + L_sm move the net off its baseline by less than the seed spread: the CPU-scale budget (500 steps on 96x128 crops) gives the losses little room."
name: table1-gd+sm-star-e2vid-pf-h5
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
