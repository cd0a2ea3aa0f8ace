# Supervised intensity-intensity pre-training on both sources, half and half: the synth-pretrain
# folder (procedural scenes rendered in 3-D, as configs/table1/pretrain-full.yaml) and natural pairs
# drawn on the fly (configs/train/pretrain-natural.yaml). Same net and schedule. Validates on the
# validation split of the synthetic scenes (its right gray frames).
#   uv run evstereo simulate --config configs/sim/synth-pretrain.yaml --out data/synth-pretrain
#   uv run evstereo train --config configs/train/pretrain-mixed.yaml --out runs/pretrain-mixed
name: pretrain-mixed
mode: supervised
data:
  train_dir: data/synth-pretrain
  generator: natural
  generator_fraction: 0.5
  val_dir: data/synth-target-val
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
steps: 3000
checkpoint_every: 100
eval_every: 250
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
