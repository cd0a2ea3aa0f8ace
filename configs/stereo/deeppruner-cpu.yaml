# Stereo net preset 'deeppruner' at 'cpu' size: evstereo.stereo.build_from_name('deeppruner', size='cpu').
# Mirrors evstereo.stereo.config.PRESETS; tests/stereo/test_config.py keeps the two equal.
name: deeppruner
max_disp_px: 48
feature_sharing: modality_specific
left_modality: {kind: image, channels: 1}
right_modality: {kind: recon, channels: 1}
scales: [4, 8, 16]
stem_width: 16
widths: [24, 32, 48]
feature_width: 32
res_blocks: 1
correlation: normalized
temperature_init: 10.0
refinement_scales: [2]
refinement_width: 16
deeppruner: {mode: best, patchmatch_samples: 8, patchmatch_iterations: 1, propagation_filter: 3,
  pruned_samples: 5, range_width: 16, aggregation_width: 12}
