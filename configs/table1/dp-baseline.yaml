# Table 1 row 'baseline (DeepPruner)' (no training): FireNet reconstruction of the right voxel grid
# fed to the pre-trained intensity-intensity DeepPruner-style net as it is (shared features).
# Not a TrainConfig: scripts/results_table1.py reads it and evaluates the pre-trained weights
# with this right input.
row: dp-baseline
model: runs/table1/dp-pretrain
right_input: recon
recon: firenet
