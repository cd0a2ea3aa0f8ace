# Table 1 row 'baseline' of the E2VID paper rows (no training): the shipped E2VID reconstruction,
# run over the 5 windows of 50 ms before each frame's own (recon_history: 5), fed to the
# `pretrain-full` intensity-intensity net as it is (shared features, no fine-tuning).
# Evaluation only: scripts/results_table1.py evaluates the parent's weights
row:
  label: "baseline (E2VID, full pretrain, 5-window history)"
  recon: e2vid
  network: aanet
  losses: none
  features: shared
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "baseline"
  about: "E2VID reconstruction after 5 earlier windows + the `pretrain (full, longer)` net, no fine-tuning"
  why:
    disagrees: "The test frames are small (128x160) and so are their disparities: the constant row, which reads no input, is itself below the paper's lowest baseline, so every EPE here is on a smaller scale than the paper's. Against that floor the baseline is where the paper puts it: a net trained on intensity pairs reads the reconstruction as little better than no input."
    agrees: "A net trained on intensity pairs reads the reconstruction as little better than no input (compare the constant row), as in the paper."
evaluate:
  right_input: recon
  recon: e2vid
  recon_history: 5
