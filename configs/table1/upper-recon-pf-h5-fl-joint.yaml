# Table 1 diagnostic as upper-recon-pf-h5-fl.yaml (ground truth on the FireNet-longer input after 5
# windows), with that FireNet fine-tuned together with the net (data.recon_trainable, lr 1e-4):
# what the event input allows when the front end may adapt too.
#   uv run evstereo train --config configs/table1/upper-recon-pf-h5-fl-joint.yaml --out runs/table1/upper-recon-pf-h5-fl-joint/seed0
row:
  label: "upper (FireNet input, full pretrain, 5-window history, FireNet longer, fine-tuned)"
  recon: firenet
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain-full
  seeds: [0]
  about: "diagnostic: upper (FireNet input, full pretrain, 5-window history, FireNet longer) with that FireNet fine-tuned together with the net (`data.recon_trainable`, FireNet's lr 1e-4): what the event input allows when the front end may adapt too"
name: table1-upper-recon-pf-h5-fl-joint
mode: supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: recon
  recon: firenet
  recon_pretrained: true
  num_bins: 5
  window_ms: 50.0
  recon_history: 5
  recon_weights: runs/recon-firenet-long/model.safetensors
  recon_trainable: true
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain-full/seed0/model.safetensors
  split_features: true
optimizer:
  lr: 0.0003
  schedule: cosine
  grad_clip: 10.0
  recon_lr: 0.0001
steps: 500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
