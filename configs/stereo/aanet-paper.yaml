# Stereo net preset 'aanet' at 'paper' size: evstereo.stereo.build_from_name('aanet', size='paper').
# Mirrors evstereo.stereo.config.PRESETS; tests/stereo/test_config.py keeps the two equal.
name: aanet
max_disp_px: 192
feature_sharing: modality_specific
left_modality: {kind: image, channels: 1}
right_modality: {kind: recon, channels: 1}
scales: [3, 6, 12]
stem_width: 32
widths: [64, 128, 160]
feature_width: 128
res_blocks: 2
correlation: normalized
temperature_init: 10.0
refinement_scales: [2, 1]
refinement_width: 32
aanet: {num_fusions: 6, num_deformable: 3, blocks_per_fusion: 1, deformable_groups: 2,
  deformable_dilation: 2}
