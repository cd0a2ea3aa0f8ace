# Table 1, stage 1: supervised intensity-intensity pre-training (the stand-in for SceneFlow) of a
# shared-feature AANet at CPU size on procedural-texture scenes (synth-pretrain family), the
# foundation of every other row. Data (15 sequences, generated for this study):
#   uv run evstereo simulate --config configs/sim/synth-pretrain.yaml \
#       --out data/synth-pretrain-small --sequences 15 --set preview=false
# Run:
#   uv run evstereo train --config configs/table1/pretrain.yaml --out runs/table1/pretrain/seed0
row:
  label: "pretrain"
  recon: gray
  network: aanet
  losses: supervised
  features: shared
  parent: null
  seeds: [0]
  about: "extra: the pre-trained net itself on gray-gray input (stage 1, no target data)"
name: table1-pretrain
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
  name: aanet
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
  aanet: {num_fusions: 3, num_deformable: 1, blocks_per_fusion: 1, deformable_groups: 2,
    deformable_dilation: 2}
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
