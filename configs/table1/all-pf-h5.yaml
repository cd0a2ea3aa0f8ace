# Variant of all.yaml from pretrain-full.yaml's net, with the FireNet reconstruction run
# recurrently over the 5 windows of 50 ms before each frame's own (data.recon_history: 5):
# the shared-feature counterpart of all-star-pf-h5.yaml.
# Table 1 row 'all': FireNet reconstruction + AANet (CPU size), all four self-supervised losses,
# ONE shared feature branch for both modalities (no split). From the pre-trained shared net:
# L_gd + L_sm alone for 200 steps, then L_cc and L_itn ramped in over 100 steps.
#   uv run evstereo train --config configs/table1/all-pf-h5.yaml --out runs/table1/all-pf-h5/seed0
row:
  label: "all (full pretrain, 5-window history)"
  recon: firenet
  network: aanet
  losses: gd+sm+cc+itn
  features: shared
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "all"
  about: "all (shared features) from `pretrain (full, longer)`, with the FireNet reconstruction run recurrently over the 5 windows of 50 ms before each frame's own (`data.recon_history: 5`) instead of from a fresh state on one window"
  why:
    undecided: "At this scale shared or split features are within the seed spread of each other: the split branches start as copies of one pre-trained branch, and 250 steps do not let them part far."
    agrees: "One feature branch must serve both modalities, so the event view is read with filters learnt on intensity, as in the paper."
    disagrees: "With shared features the same losses did better than with features per modality: at this scale the split branches start from one pre-trained branch and 250 steps do not let them part usefully."
name: table1-all-pf-h5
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
  split_features: false
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  rho: 1.0
  scales: [1, 2, 4]
  ramp_start_step: 200
  ramp_steps: 100
optimizer:
  lr: 0.0002
  grad_clip: 10.0
steps: 350
checkpoint_every: 50
eval_every: 50
log_every: 10
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
