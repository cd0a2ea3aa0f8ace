# Table 1 row 'baseline (full pretrain)' (no training): FireNet reconstruction of the right voxel
# grid fed to the stronger pre-trained net of pretrain-full.yaml as it is (shared features, no
# fine-tuning): the baseline of the '(full pretrain)' rows.
# Not a TrainConfig: scripts/results_table1.py reads it and evaluates the pre-trained weights
# with this right input.
row: baseline-pf
model: runs/table1/pretrain-full
right_input: recon
recon: firenet
