# Table 1 row 'upper': the upper bound. Both views intensity (the right sensor's sharp gray
# frame), the pre-trained shared net fine-tuned WITH ground truth on the target training split.
#   uv run evstereo train --config configs/table1/upper.yaml --out runs/table1/upper/seed0
row:
  label: "upper"
  recon: gray
  network: aanet
  losses: supervised
  features: shared
  parent: pretrain
  seeds: [0]
  about: "upper bound: gray-gray input, fine-tuned with ground truth on the target train split"
name: table1-upper
mode: supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: gray
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain/seed0/model.safetensors
  split_features: false
optimizer:
  lr: 0.0003
  schedule: cosine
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
