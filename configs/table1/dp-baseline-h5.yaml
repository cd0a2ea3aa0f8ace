# Variant of dp-baseline.yaml with the FireNet reconstruction run recurrently over the 5 windows
# of 50 ms before each frame's own (recon_history: 5):
# Table 1 row 'baseline (DeepPruner)' (no training): FireNet reconstruction of the right voxel grid
# fed to the pre-trained intensity-intensity DeepPruner-style net as it is (shared features).
# Not a TrainConfig: scripts/results_table1.py reads it and evaluates the pre-trained weights
# with this right input.
row: dp-baseline-h5
model: runs/table1/dp-pretrain
right_input: recon
recon: firenet
recon_history: 5
