# Reconstruction training set: target-family scenes at 128x160, 40 right gray frames per sequence
# at 50 fps (targets every 20 ms; the trainer also skips frames for 40 and 60 ms windows).
# The left camera is not used by the reconstruction trainer: supersample 1, short exposure.
# Generated three times with a different event preset (and seed) per part, then concatenated by
# listing the three folders in configs/recon/train-*.yaml (simulator augmentation):
#   uv run evstereo simulate --config configs/sim/recon-train.yaml --out data/recon-train-clean
#   uv run evstereo simulate --config configs/sim/recon-train.yaml --out data/recon-train-v2e \
#       --set event_preset=v2e_default --set seed=611
#   uv run evstereo simulate --config configs/sim/recon-train.yaml --out data/recon-train-noisy \
#       --set event_preset=noisy --set seed=612
name: recon-train
family: target
rig: cpu
sequences: 12
seed: 610
frames: 40
fps: 50.0
exposure_ms: 4.0
lead_ms: 50.0
supersample: 1
right_supersample: 2
max_subframe_motion_px: 0.5
max_subframes_per_frame: 64
event_preset: clean
left_gain: 0.9
left_gamma: 2.2
right_gain: 0.8
compression: gzip
preview: false
