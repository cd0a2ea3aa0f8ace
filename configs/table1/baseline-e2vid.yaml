# Table 1 row 'baseline (E2VID)' (no training): the shipped E2VID reconstruction of the right
# voxel grid fed to the pre-trained intensity-intensity stereo net as it is (shared features, no
# fine-tuning). Read by scripts/results_table1.py.
row: baseline-e2vid
model: runs/table1/pretrain
right_input: recon
recon: e2vid
