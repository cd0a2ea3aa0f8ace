# All four losses ramped in (the paper's all*), continuing configs/train/firenet-gd+sm-star-natural.yaml
# (FireNet front end, frozen, 5 windows of history). Never reads ground truth.
#   uv run evstereo train --config configs/train/firenet-all-star-natural.yaml --out runs/firenet-all-star-natural
# Its FireNet (data.recon_weights) is the FireNet of the `firenet` model shipped until the seeded
# Table 1 chose the shipped models (trained longer, then fine-tuned with its stereo net), kept in
# checkpoints/recon-firenet-fl-joint.
name: firenet-all-star-natural
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  right_input: recon
  recon: firenet
  recon_pretrained: true
  recon_history: 5
  recon_weights: checkpoints/recon-firenet-fl-joint/model.safetensors
  num_bins: 5
  window_ms: 50.0
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/firenet-gd+sm-star-natural/model.safetensors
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
