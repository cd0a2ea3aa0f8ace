# Reconstruction validation set (seeds of its own, never the test split): target-family scenes at 128x160, 30 right gray frames
# per sequence at 50 fps, the v2e_default event preset (threshold mismatch, low-pass, leak, shot
# noise, refractory period).
#   uv run evstereo simulate --config configs/sim/recon-val.yaml --out data/recon-val
name: recon-val
family: target
rig: cpu
sequences: 4
seed: 630
frames: 30
fps: 50.0
exposure_ms: 4.0
lead_ms: 50.0
supersample: 1
right_supersample: 2
max_subframe_motion_px: 0.5
max_subframes_per_frame: 64
event_preset: v2e_default
left_gain: 0.9
left_gamma: 2.2
right_gain: 0.8
compression: gzip
preview: false
