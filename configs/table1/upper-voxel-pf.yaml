# Variant fine-tuned from pretrain-full.yaml's net instead of pretrain.yaml's (the rest as in upper-voxel.yaml):
# Table 1 diagnostic row 'upper (voxel input)': the input-limited bound of the voxel rows. The
# right voxel grid (50 ms of events before the left frame, as in voxel*), features split per
# modality from the pre-trained net as in voxel*, but fine-tuned WITH ground truth on the target
# training split (schedule of 'upper'). The gap between 'upper' (sharp gray right frame) and
# this row is what the event input itself costs; the gap from this row to voxel* is what the
# self-supervised losses cost.
#   uv run evstereo train --config configs/table1/upper-voxel-pf.yaml --out runs/table1/upper-voxel-pf/seed0
row:
  label: "upper (voxel input, full pretrain)"
  recon: voxel
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "upper"
  about: "diagnostic: upper (voxel input) fine-tuned from `pretrain (full, longer)`, the pre-training of the shipped model"
name: table1-upper-voxel-pf
mode: supervised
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
  path: runs/table1/pretrain-full/seed0/model.safetensors
  split_features: true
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
