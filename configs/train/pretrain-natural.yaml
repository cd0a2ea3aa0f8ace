# Supervised intensity-intensity pre-training on natural stereo pairs drawn on the fly
# (evstereo.sim.natural_pairs: dead-leaves scenes of many occluding, slanted and curved
# surfaces, photographs, procedural, flat and fine textures, thin structures, and independent
# gain, gamma, blur and noise per camera), instead of the synth-pretrain folder. Same net and
# schedule as configs/table1/pretrain-full.yaml. Validates on 64 pairs of the generator drawn
# from seeds of their own (no folder needed).
#   uv run evstereo train --config configs/train/pretrain-natural.yaml --out runs/pretrain-natural
name: pretrain-natural
mode: supervised
data:
  generator: natural
  generator_val_samples: 64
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
