# Synthetic test data for event-based frame interpolation: target scenes at 128x160 (test seeds),
# short exposures (sharp key frames) at 10 fps; the middle of three frames is interpolated
# from the outer two (200 ms apart) and compared with the true one.
# Generate: uv run evstereo simulate --config configs/sim/synth-interp-test.yaml --out data/synth-interp-test
name: synth-interp-test
family: target
rig: cpu
sequences: 8
seed: 300
frames: 3
fps: 10.0
exposure_ms: 2.0
lead_ms: 100.0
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
