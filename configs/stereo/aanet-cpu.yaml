# Stereo net preset 'aanet' at 'cpu' size: evstereo.stereo.build_from_name('aanet', size='cpu').
# Mirrors evstereo.stereo.config.PRESETS; tests/stereo/test_config.py keeps the two equal.
name: aanet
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
aanet: {num_fusions: 3, num_deformable: 1, blocks_per_fusion: 1, deformable_groups: 2,
  deformable_dilation: 2}
