# FireNet trained on the reconstruction sets (three event presets concatenated), CPU scale.
#   nohup uv run evstereo train-recon --config configs/recon/train-firenet.yaml \
#       --out runs/recon-firenet > runs/recon-firenet.log 2>&1 &
name: train-firenet
model: configs/recon/firenet.yaml
model_overrides: []
train_dirs:
  - data/recon-train-clean
  - data/recon-train-v2e
  - data/recon-train-noisy
val_dir: data/recon-val
val_max_sequences: 3
crop: [48, 64]
frame_strides: [1, 2, 3]
hflip: true
vflip: true
voxel_scale: [0.7, 1.3]
polarity_imbalance: 0.2
batch_size: 4
chunk_length: 5
chunks_per_clip: 2
steps: 1300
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
threads: 1  # one thread: on the shared 2-core machine two threads ran ~20x slower (OpenMP under contention)
max_minutes: 18.0
out_dir: runs/recon-firenet
export: src/evstereo/weights/recon-firenet.safetensors
