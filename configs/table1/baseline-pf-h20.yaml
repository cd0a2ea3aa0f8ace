# Table 1 row 'baseline (full pretrain, 20-window history)' (no training): as baseline-pf.yaml,
# with the FireNet reconstruction run recurrently over the 20 windows of 50 ms before each
# frame's own (recon_history: 20) instead of from a fresh state on one window.
# Not a TrainConfig: scripts/results_table1.py reads it and evaluates the pre-trained weights
# with this right input.
row: baseline-pf-h20
model: runs/table1/pretrain-full
right_input: recon
recon: firenet
recon_history: 20
