# The self-supervised fine-tuning of the shipped recipe's last stage (all four losses ramped in,
# on the synth-target training folder, no ground truth), started from the supervised natural
# ceiling (configs/train/natural-supervised-voxel.yaml: the natural-pair pre-training fine-tuned
# with the ground truth of simulated natural pairs with events) instead of a self-supervised
# gd+sm stage: a pre-training on simulated events with labels, then fine-tuning without them.
#   uv run evstereo train --config configs/train/voxel-star-supervised.yaml --out runs/voxel-star-supervised
name: voxel-star-supervised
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
  path: runs/natural-supervised-voxel/model.safetensors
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
