# The FireNet framework (the paper's main one) on the natural-pair backbone: L_gd + L_sm, features
# split per modality, on FireNet reconstructions after the 5 windows before each frame's own,
# by the FireNet named below (frozen), fine-tuned from
# configs/train/pretrain-natural.yaml on the synth-target training folder. Never reads ground truth.
#   uv run evstereo train --config configs/train/firenet-gd+sm-star-natural.yaml --out runs/firenet-gd+sm-star-natural
# Its FireNet (data.recon_weights) is the FireNet of the `firenet` model shipped until the seeded
# Table 1 chose the shipped models (trained longer, then fine-tuned with its stereo net), kept in
# checkpoints/recon-firenet-fl-joint.
name: firenet-gd+sm-star-natural
mode: self_supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  right_input: recon
  recon: firenet
  recon_pretrained: true
  num_bins: 5
  window_ms: 50.0
  recon_history: 5
  recon_weights: checkpoints/recon-firenet-fl-joint/model.safetensors
  crop: [96, 128]
  batch_size: 4
  workers: 0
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
steps: 500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
