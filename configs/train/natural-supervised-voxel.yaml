# The sim-to-real ceiling of the event side: the natural-pair pre-training
# (configs/train/pretrain-natural.yaml) fine-tuned with ground-truth disparity on natural pairs
# whose right view is the voxel grid of events (the right image moving into its pose along a
# random motion through a clean or noisy sensor, as in configs/train/natural-gd+sm-star.yaml).
# The supervised counterpart of the self-supervised natural chain: what the net and the
# simulated events allow on real images when the loss is not the limit. Validates on 32
# generated pairs with ground truth drawn from seeds of their own.
#   uv run evstereo train --config configs/train/natural-supervised-voxel.yaml --out runs/natural-supervised-voxel
name: natural-supervised-voxel
mode: supervised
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
optimizer:
  lr: 0.0003
  schedule: cosine
  grad_clip: 10.0
steps: 1500
checkpoint_every: 100
eval_every: 250
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
