# Table 1 row 'baseline (E2VID)' (no training): the shipped E2VID reconstruction of the right
# voxel grid fed to the pre-trained intensity-intensity stereo net as it is (shared features, no
# fine-tuning). Read by scripts/results_table1.py.
row:
  label: "baseline (E2VID)"
  recon: e2vid
  network: aanet
  losses: none
  features: shared
  parent: pretrain
  seeds: [0]
  about: "E2VID reconstruction + pre-trained intensity-intensity AANet, no fine-tuning"
evaluate:
  right_input: recon
  recon: e2vid
