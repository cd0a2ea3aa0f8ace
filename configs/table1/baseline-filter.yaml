# Table 1 extra row 'baseline-filter' (no training): the non-learned filter reconstruction
# (evstereo.recon 'filter', no weights) of the right voxel grid fed to the pre-trained
# intensity-intensity stereo net as it is. Read by scripts/results_table1.py.
row:
  label: "baseline-filter"
  recon: filter
  network: aanet
  losses: none
  features: shared
  parent: pretrain
  seeds: [0]
  about: "extra: non-learned filter reconstruction + pre-trained AANet, no fine-tuning"
evaluate:
  right_input: recon
  recon: filter
