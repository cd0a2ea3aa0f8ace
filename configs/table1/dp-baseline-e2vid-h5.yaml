# Table 1 row 'baseline' of the E2VID + DeepPruner cell (no training): the shipped E2VID
# reconstruction, run over the 5 windows of 50 ms before each frame's own (recon_history: 5), fed
# to the pre-trained intensity-intensity DeepPruner-style net (dp-pretrain) as it is.
# Evaluation only: scripts/results_table1.py evaluates the parent's weights with this right input.
row:
  label: "baseline (E2VID, DeepPruner, 5-window history)"
  recon: e2vid
  network: deeppruner
  losses: none
  features: shared
  parent: dp-pretrain
  seeds: [0, 1, 2]
  paper_row: "baseline"
  about: "E2VID reconstruction after 5 earlier windows + the pre-trained DeepPruner-style net, no fine-tuning"
  why:
    disagrees: "The test frames are small (128x160) and so are their disparities: the constant row, which reads no input, is itself below the paper's lowest baseline, so every EPE here is on a smaller scale than the paper's. Against that floor the baseline is where the paper puts it: a net trained on intensity pairs reads the reconstruction as little better than no input."
    agrees: "A net trained on intensity pairs reads the reconstruction as little better than no input (compare the constant row), as in the paper."
evaluate:
  right_input: recon
  recon: e2vid
  recon_history: 5
