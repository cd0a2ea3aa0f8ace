# Table 1 diagnostic row 'upper (voxel input)': the input-limited bound of the voxel rows. The
# right voxel grid (50 ms of events before the left frame, as in voxel*), features split per
# modality from the pre-trained net as in voxel*, but fine-tuned WITH ground truth on the target
# training split (schedule of 'upper'). The gap between 'upper' (sharp gray right frame) and
# this row is what the event input itself costs; the gap from this row to voxel* is what the
# self-supervised losses cost.
#   uv run evstereo train --config configs/table1/upper-voxel.yaml --out runs/table1/upper-voxel/seed0
row:
  label: "upper (voxel input)"
  recon: voxel
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain
  seeds: [0]
  about: "diagnostic: the voxel grid fed directly, fine-tuned with ground truth on the target train split (what the event input allows; voxel* is the same input without ground truth)"
name: table1-upper-voxel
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
  path: runs/table1/pretrain/seed0/model.safetensors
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
