# Table 1 row 'baseline (full pretrain)' (no training): FireNet reconstruction of the right voxel
# grid fed to the stronger pre-trained net of pretrain-full.yaml as it is (shared features, no
# fine-tuning): the baseline of the '(full pretrain)' rows.
# Evaluation only: scripts/results_table1.py evaluates the parent's weights
# with this right input.
row:
  label: "baseline (full pretrain)"
  recon: firenet
  network: aanet
  losses: none
  features: shared
  parent: pretrain-full
  seeds: [0]
  about: "FireNet reconstruction + the `pretrain (full, longer)` net, no fine-tuning"
evaluate:
  right_input: recon
  recon: firenet
