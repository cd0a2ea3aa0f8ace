# Table 1 row 'baseline (full pretrain, 5-window history)' (no training): as baseline-pf.yaml,
# with the FireNet reconstruction run recurrently over the 5 windows of 50 ms before each
# frame's own (recon_history: 5) instead of from a fresh state on one window.
# Evaluation only: scripts/results_table1.py evaluates the parent's weights
# with this right input.
row:
  label: "baseline (full pretrain, 5-window history)"
  recon: firenet
  network: aanet
  losses: none
  features: shared
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "baseline"
  about: "baseline (full pretrain) with the FireNet reconstruction run recurrently over the 5 windows of 50 ms before each frame's own (`data.recon_history: 5`) instead of from a fresh state on one window"
  why:
    disagrees: "The test frames are small (128x160) and so are their disparities: the constant row, which reads no input, is itself below the paper's lowest baseline, so every EPE here is on a smaller scale than the paper's. Against that floor the baseline is where the paper puts it: a net trained on intensity pairs reads the reconstruction as little better than no input."
    agrees: "A net trained on intensity pairs reads the reconstruction as little better than no input (compare the constant row), as in the paper."
evaluate:
  right_input: recon
  recon: firenet
  recon_history: 5
