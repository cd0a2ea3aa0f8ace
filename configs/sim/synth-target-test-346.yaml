# Synthetic intensity-event stereo data: photo-texture target scenes at 260x346 (test split).
# Generate: uv run evstereo simulate --config configs/sim/synth-target-test-346.yaml --out data/synth-target-test-346
name: synth-target-test-346
family: target
rig: davis346
sequences: 8
seed: 1300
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
