# Smoke test of supervised pre-training (intensity-intensity) on a tiny synthetic set: a few
# seconds on a CPU. Make the data first:
#   uv run evstereo simulate --config configs/sim/synth-pretrain.yaml --out data/smoke \
#       --sequences 2 --set frames=3 --set height=32 --set width=48 --set preview=false
# then: uv run evstereo train --config configs/train/smoke-supervised.yaml --out runs/smoke-sup
name: smoke-supervised
mode: supervised
data:
  train_dir: data/smoke
  val_dir: data/smoke
  right_input: gray
  crop: [32, 48]
  batch_size: 2
  workers: 0
  val_max_samples: 2
model:
  name: aanet
  max_disp_px: 16
  feature_sharing: shared
  left_modality: {kind: image, channels: 1}
  right_modality: {kind: image, channels: 1}
  scales: [4, 8, 16]
  stem_width: 8
  widths: [8, 8, 8]
  feature_width: 8
  refinement_scales: [2, 1]
  refinement_width: 8
  aanet: {num_fusions: 1, num_deformable: 0}
optimizer:
  lr: 0.001
steps: 6
checkpoint_every: 3
eval_every: 3
log_every: 1
seed: 0
device: cpu
threads: 1
tensorboard: true
