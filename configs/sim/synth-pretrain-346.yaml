# Synthetic intensity-event stereo data: procedural-texture scenes at 260x346 (DAVIS346 size) for pre-training.
# Generate: uv run evstereo simulate --config configs/sim/synth-pretrain-346.yaml --out data/synth-pretrain-346
name: synth-pretrain-346
family: pretrain
rig: davis346
sequences: 20
seed: 1100
frames: 10
fps: 25.0
exposure_ms: 12.0
lead_ms: 50.0
supersample: 3
right_supersample: 2
max_subframe_motion_px: 0.5
max_subframes_per_frame: 64
event_preset: clean
left_gain: 0.9
left_gamma: 2.2
right_gain: 0.8
compression: gzip
preview: true
