# Blur-heavy synthetic test data for event-based deblurring (EDI): photo-texture target scenes at
# 128x160 (test seeds), a 300 ms left exposure over which the image moves 8-20 px (the EDI
# paper's examples), and events from 300 ms before the first exposure.
# Generate: uv run evstereo simulate --config configs/sim/synth-blur-test.yaml --out data/synth-blur-test
name: synth-blur-test
family: target
rig: cpu
sequences: 8
seed: 300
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
