# Synthetic intensity-event stereo data: photo-texture target scenes at 128x160 (validation split: seeds of its own, for choosing settings of classical matchers; never the test split).
# Generate: uv run evstereo simulate --config configs/sim/synth-target-val.yaml --out data/synth-target-val
name: synth-target-val
family: target
rig: cpu
sequences: 4
seed: 700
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
