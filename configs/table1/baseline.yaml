# Table 1 row 'baseline' (no training): FireNet reconstruction of the right voxel grid fed to the
# pre-trained intensity-intensity stereo net as it is (shared features, no fine-tuning).
# Not a TrainConfig: scripts/results_table1.py reads it and evaluates the pre-trained weights
# with this right input.
row: baseline
model: runs/table1/pretrain
right_input: recon
recon: firenet
