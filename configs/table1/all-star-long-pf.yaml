# Table 1 recipe row 'all* (longer, full pretrain)': continues the final weights of the all-star-pf run with all four
# losses at the paper's weights (the ramp is over) for 750 more steps on the full
# synth-target-train set (30 sequences), Adam lr 1e-4 with a cosine decay to 1e-5: does the
# self-supervised fine-tuning keep improving past the minutes-scale schedule? Never reads
# ground truth for training.
#   uv run evstereo simulate --config configs/sim/synth-target-train.yaml --out data/synth-target-train
#   uv run evstereo train --config configs/table1/all-star-long-pf.yaml --out runs/table1/all-star-long-pf/seed0
row:
  label: "all* (longer, full pretrain)"
  recon: firenet
  network: aanet
  losses: gd+sm+cc+itn
  features: modality_specific
  parent: all-star-pf
  seeds: [0]
  about: "recipe: all* (full pretrain) continued for 750 more steps on the full target train set (30 sequences), cosine lr decay"
name: table1-all-star-long-pf
mode: self_supervised
data:
  train_dir: data/synth-target-train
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
  path: runs/table1/all-star-pf/seed0/model.safetensors
  split_features: false
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  rho: 1.0
  scales: [1, 2, 4]
optimizer:
  lr: 0.0001
  schedule: cosine
  min_lr_ratio: 0.1
  grad_clip: 10.0
steps: 750
checkpoint_every: 50
eval_every: 125
log_every: 10
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
