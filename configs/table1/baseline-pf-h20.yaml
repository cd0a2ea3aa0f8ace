# Table 1 row 'baseline (full pretrain, 20-window history)' (no training): as baseline-pf.yaml,
# with the FireNet reconstruction run recurrently over the 20 windows of 50 ms before each
# frame's own (recon_history: 20) instead of from a fresh state on one window.
# Evaluation only: scripts/results_table1.py evaluates the parent's weights
# with this right input.
row:
  label: "baseline (full pretrain, 20-window history)"
  recon: firenet
  network: aanet
  losses: none
  features: shared
  parent: pretrain-full
  seeds: [0]
  about: "baseline (full pretrain) with the FireNet reconstruction run recurrently over the 20 windows of 50 ms before each frame's own (`data.recon_history: 20`) instead of from a fresh state on one window"
evaluate:
  right_input: recon
  recon: firenet
  recon_history: 20
