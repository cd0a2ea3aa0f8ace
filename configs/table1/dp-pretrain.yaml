# Table 1, stage 1 for the DeepPruner rows: supervised intensity-intensity pre-training of a
# shared-feature DeepPruner-style net at CPU size (configs/stereo/deeppruner-cpu.yaml layout) on
# the same procedural-texture scenes and schedule as configs/table1/pretrain.yaml (AANet).
#   uv run evstereo train --config configs/table1/dp-pretrain.yaml --out runs/table1/dp-pretrain/seed0
row:
  label: "pretrain (DeepPruner)"
  recon: gray
  network: deeppruner
  losses: supervised
  features: shared
  parent: null
  seeds: [0, 1, 2]
  about: "extra: the pre-trained DeepPruner on gray-gray input (stage 1, no target data)"
name: table1-dp-pretrain
mode: supervised
data:
  train_dir: data/synth-pretrain-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: gray
  crop: [96, 128]
  batch_size: 4
  workers: 0
model:
  name: deeppruner
  max_disp_px: 48
  feature_sharing: shared
  left_modality: {kind: image, channels: 1}
  right_modality: {kind: image, channels: 1}
  scales: [4, 8, 16]
  stem_width: 16
  widths: [24, 32, 48]
  feature_width: 32
  res_blocks: 1
  correlation: normalized
  temperature_init: 10.0
  refinement_scales: [2]
  refinement_width: 16
  deeppruner: {mode: best, patchmatch_samples: 8, patchmatch_iterations: 1, propagation_filter: 3,
    pruned_samples: 5, range_width: 16, aggregation_width: 12}
optimizer:
  lr: 0.001
  schedule: cosine
  warmup_steps: 50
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
