# Table 1 row 'baseline (full pretrain, 5-window history, FireNet longer)' (no training): as
# baseline-pf-h5.yaml.
# With FireNet trained about 8x longer (configs/recon/train-firenet-long.yaml, read from
# runs/recon-firenet-long/model.safetensors through data.recon_weights) instead of the shipped one.
# Evaluation only: scripts/results_table1.py evaluates the parent's weights.
row:
  label: "baseline (full pretrain, 5-window history, FireNet longer)"
  recon: firenet
  network: aanet
  losses: none
  features: shared
  parent: pretrain-full
  seeds: [0]
  about: "baseline (full pretrain, 5-window history) with FireNet trained about 8x longer (`configs/recon/train-firenet-long.yaml`, `data.recon_weights`) instead of the shipped one"
evaluate:
  right_input: recon
  recon: firenet
  recon_history: 5
  recon_weights: runs/recon-firenet-long/model.safetensors
