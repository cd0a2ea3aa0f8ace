# All four losses, ramped in (the paper's `all*`), continuing configs/train/natural-gd+sm-star.yaml
# on the same generated natural pairs and events: lambda_cc and lambda_itn ramp from 0 to the
# paper's 0.025 / 0.005 over 100 steps. Never reads ground truth; validates on 32 generated
# pairs with ground truth drawn from seeds of their own.
#   uv run evstereo train --config configs/train/natural-all-star.yaml --out runs/natural-all-star
name: natural-all-star
mode: self_supervised
data:
  generator: natural
  generator_val_samples: 32
  right_input: voxel
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 1
init_from:
  path: runs/natural-gd+sm-star/model.safetensors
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
