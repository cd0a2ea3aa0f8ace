# Table 1 extra row 'baseline-filter' (no training): the non-learned filter reconstruction
# (evstereo.recon 'filter', no weights) of the right voxel grid fed to the pre-trained
# intensity-intensity stereo net as it is. Read by scripts/results_table1.py.
row: baseline-filter
model: runs/table1/pretrain
right_input: recon
recon: filter
