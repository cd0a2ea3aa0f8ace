# Recipe ablation 'all* (no ramp)': FireNet reconstruction + AANet, all four losses at the paper's
# weights from step 0 (no L_gd + L_sm warm-up, no ramp), features split per modality straight
# from the pre-trained shared net; 200 steps (compare with gd+sm* at the same step). Never reads ground
# truth for training.
#   uv run evstereo train --config configs/table1/all-star-noramp.yaml \
#       --out runs/table1/all-star-noramp/seed0
row:
  label: "all* (no ramp)"
  recon: firenet
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: pretrain
  seeds: [0]
  about: "recipe ablation: all four losses at the paper's weights from step 0, straight from the pre-trained net (no warm-up, no ramp)"
name: table1-all-star-noramp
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
  path: runs/table1/pretrain/seed0/model.safetensors
  split_features: true
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  rho: 1.0
  scales: [1, 2, 4]
optimizer:
  lr: 0.0002
  grad_clip: 10.0
steps: 200
checkpoint_every: 50
eval_every: 50
log_every: 10
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
