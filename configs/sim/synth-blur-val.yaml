# Blur-heavy synthetic VALIDATION data for event-based deblurring (EDI): synth-blur-test's
# recipe with its own seed (310; the test set uses 300). Choices (the demo's alignment variant,
# EDI options) are made on this set, never on synth-blur-test.
# Generate: uv run evstereo simulate --config configs/sim/synth-blur-val.yaml --out data/synth-blur-val
name: synth-blur-val
family: target
rig: cpu
sequences: 8
seed: 310
frames: 2
fps: 3.0
exposure_ms: 300.0
lead_ms: 300.0
supersample: 3
right_supersample: 2
max_subframe_motion_px: 0.5
max_subframes_per_frame: 64
event_preset: clean
left_gain: 0.9
left_gamma: 2.2
right_gain: 0.8
compression: gzip
preview: false
