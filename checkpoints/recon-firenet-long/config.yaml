name: train-firenet-long
model: configs/recon/firenet.yaml
model_overrides: []
train_dirs:
- data/recon-train-clean
- data/recon-train-v2e
- data/recon-train-noisy
val_dir: data/recon-val
val_max_sequences: 3
crop:
- 48
- 64
frame_strides:
- 1
- 2
- 3
hflip: true
vflip: true
voxel_scale:
- 0.7
- 1.3
polarity_imbalance: 0.2
batch_size: 6
chunk_length: 5
chunks_per_clip: 2
steps: 7000
lr: 0.002
lr_min_fraction: 0.05
weight_decay: 0.0
grad_clip: 1.0
l1_weight: 1.0
ssim_weight: 1.0
temporal_weight: 0.5
checkpoint_every: 100
log_every: 10
val_every: 0
seed: 0
threads: 1
max_minutes: 70.0
out_dir: runs/recon-firenet-long
export: null
