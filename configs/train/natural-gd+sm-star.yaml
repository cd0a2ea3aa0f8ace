# Self-supervised fine-tuning (L_gd + L_sm, the paper's `*`: features split per modality) of
# the natural-pair pre-training (configs/train/pretrain-natural.yaml) on the voxel grid of
# events. The data are natural pairs drawn on the fly whose right image moves into its pose
# along a random motion (pan, jitter, pan with shake, zoom; 0.15-0.9 widths/s) through a clean
# or a noisy sensor (evstereo.sim.natural_pairs.draw_right_events). Never reads ground truth;
# validates on 32 generated pairs with ground truth drawn from seeds of their own.
#   uv run evstereo train --config configs/train/natural-gd+sm-star.yaml --out runs/natural-gd+sm-star
name: natural-gd+sm-star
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
  path: runs/pretrain-natural/model.safetensors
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
