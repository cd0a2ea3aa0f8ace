# Smoke test of self-supervised fine-tuning (all four losses) on the tiny set of
# smoke-supervised.yaml, starting from its weights with the features split per modality:
#   uv run evstereo train --config configs/train/smoke-self-supervised.yaml --out runs/smoke-ssl
name: smoke-self-supervised
mode: self_supervised
data:
  train_dir: data/smoke
  val_dir: data/smoke
  right_input: voxel
  num_bins: 5
  crop: [32, 48]
  batch_size: 2
  workers: 0
  val_max_samples: 2
init_from:
  path: runs/smoke-sup/model.safetensors
  split_features: true
loss:
  weight_gd: 1.0
  weight_sm: 0.1
  weight_cc: 0.025
  weight_itn: 0.005
  ramp_start_step: 2
  ramp_steps: 2
optimizer:
  lr: 0.0001
steps: 6
checkpoint_every: 3
eval_every: 3
log_every: 1
seed: 0
device: cpu
threads: 1
