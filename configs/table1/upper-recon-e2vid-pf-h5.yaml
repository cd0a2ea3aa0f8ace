# Table 1 diagnostic row 'upper (E2VID input, full pretrain, 5-window history)': the
# input-limited bound of the E2VID rows with history. The E2VID reconstruction run over the
# 5 windows of 50 ms before each frame's own (as in all* (E2VID, full pretrain, 5-window history)),
# features split per modality from pretrain-full.yaml's net, but fine-tuned WITH ground truth
# on the target training split (schedule of 'upper'). The gap between 'upper' and this row is
# what the reconstructed input costs; the gap from this row to the self-supervised rows is what
# the losses cost.
#   uv run evstereo train --config configs/table1/upper-recon-e2vid-pf-h5.yaml --out runs/table1/upper-recon-e2vid-pf-h5/seed0
row:
  label: "upper (E2VID input, full pretrain, 5-window history)"
  recon: e2vid
  network: aanet
  losses: supervised
  features: modality_specific
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "upper"
  about: "diagnostic: the E2VID reconstruction after 5 earlier windows, fine-tuned with ground truth from `pretrain (full, longer)` (what that input allows; all* (E2VID, full pretrain, 5-window history) is the same input without ground truth)"
name: table1-upper-recon-e2vid-pf-h5
mode: supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: recon
  recon: e2vid
  recon_pretrained: true
  num_bins: 5
  window_ms: 50.0
  recon_history: 5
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
steps: 500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
