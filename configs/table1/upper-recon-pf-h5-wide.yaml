# Variant of upper-recon-pf-h5.yaml from the wider pre-trained net (pretrain-full-wide.yaml):
# Table 1 diagnostic row 'upper (FireNet input, full pretrain, 5-window history)': the
# input-limited bound of the FireNet rows with history. The FireNet reconstruction run over the
# 5 windows of 50 ms before each frame's own (as in all* (full pretrain, 5-window history)),
# features split per modality from pretrain-full.yaml's net, but fine-tuned WITH ground truth
# on the target training split (schedule of 'upper'). The gap between 'upper' and this row is
# what the reconstructed input costs; the gap from this row to the self-supervised rows is what
# the losses cost.
#   uv run evstereo train --config configs/table1/upper-recon-pf-h5-wide.yaml --out runs/table1/upper-recon-pf-h5-wide/seed0
row:
  label: "upper (FireNet input, full pretrain, 5-window history, wide)"
  recon: firenet
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain-full-wide
  seeds: [0]
  about: "upper (FireNet input, full pretrain, 5-window history) from `pretrain (full, longer, wide)` (a wider net)"
name: table1-upper-recon-pf-h5-wide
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
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain-full-wide/seed0/model.safetensors
  split_features: true
optimizer:
  lr: 0.0003
  schedule: cosine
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
