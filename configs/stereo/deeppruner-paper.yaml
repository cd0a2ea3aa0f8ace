# Stereo net preset 'deeppruner' at 'paper' size: evstereo.stereo.build_from_name('deeppruner', size='paper').
# Mirrors evstereo.stereo.config.PRESETS; tests/stereo/test_config.py keeps the two equal.
name: deeppruner
max_disp_px: 192
feature_sharing: modality_specific
left_modality: {kind: image, channels: 1}
right_modality: {kind: recon, channels: 1}
scales: [4, 8, 16]
stem_width: 32
widths: [64, 128, 160]
feature_width: 32
res_blocks: 2
correlation: normalized
temperature_init: 10.0
refinement_scales: [2, 1]
refinement_width: 32
deeppruner: {mode: best, patchmatch_samples: 12, patchmatch_iterations: 2, propagation_filter: 3,
  pruned_samples: 7, range_width: 32, aggregation_width: 32}
