# As configs/table1/voxel-gd+sm-star-pf.yaml (L_gd + L_sm, features split per modality, on the
# synth-target training folder's voxel grids; never reads ground truth), fine-tuned from the
# mixed pre-training (configs/train/pretrain-mixed.yaml: the synth-pretrain folder and natural
# pairs, half and half) instead of pretrain-full:
# the one change is the backbone's pre-training data.
#   uv run evstereo train --config configs/train/voxel-gd+sm-star-mixed.yaml --out runs/voxel-gd+sm-star-mixed
name: voxel-gd+sm-star-mixed
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  right_input: voxel
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/pretrain-mixed/model.safetensors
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
steps: 600
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
