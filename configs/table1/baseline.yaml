# Table 1 row 'baseline' (no training): FireNet reconstruction of the right voxel grid fed to the
# pre-trained intensity-intensity stereo net as it is (shared features, no fine-tuning).
# Evaluation only: scripts/results_table1.py evaluates the parent's weights
# with this right input.
row:
  label: "baseline"
  recon: firenet
  network: aanet
  losses: none
  features: shared
  parent: pretrain
  seeds: [0]
  about: "FireNet reconstruction + pre-trained intensity-intensity AANet, no fine-tuning"
evaluate:
  right_input: recon
  recon: firenet
