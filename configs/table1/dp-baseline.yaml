# Table 1 row 'baseline (DeepPruner)' (no training): FireNet reconstruction of the right voxel grid
# fed to the pre-trained intensity-intensity DeepPruner-style net as it is (shared features).
# Evaluation only: scripts/results_table1.py evaluates the parent's weights
# with this right input.
row:
  label: "baseline (DeepPruner)"
  recon: firenet
  network: deeppruner
  losses: none
  features: shared
  parent: dp-pretrain
  seeds: [0]
  about: "FireNet reconstruction + pre-trained intensity-intensity DeepPruner, no fine-tuning"
evaluate:
  right_input: recon
  recon: firenet
