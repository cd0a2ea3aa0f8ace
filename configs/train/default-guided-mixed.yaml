# configs/train/default-guided.yaml with half of the samples natural pairs drawn on the fly
# (`data.generator: natural`, their right events simulated as they are drawn), where the
# sgbm-voxel hints are better than on the synthetic target scenes. Never reads ground truth.
#   uv run evstereo train --config configs/train/default-guided-mixed.yaml --out runs/default-guided-mixed
name: default-guided-mixed
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  generator: natural
  generator_fraction: 0.5
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: recon
  recon: firenet
  recon_pretrained: true
  num_bins: 5
  window_ms: 50.0
  recon_history: 5
  recon_weights: src/evstereo/weights/stereo-default.recon.safetensors
  recon_trainable: true
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: src/evstereo/weights/stereo-default.safetensors
  split_features: false
guidance:  # the hints of the run kept in checkpoints/ (SGBM's defaults then)
  strength: 3.0
  width: 2.0
  hint_block_px: 5
  hint_uniqueness: 10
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
  recon_lr: 0.0001
steps: 250
checkpoint_every: 50
eval_every: 50
log_every: 10
seed: 0
device: cpu
threads: 2
tensorboard: false
progress: false
