# Table 1 row 'baseline (full pretrain, 5-window history, FireNet longer)' (no training): as
# baseline-pf-h5.yaml.
# With FireNet trained about 8x longer (configs/recon/train-firenet-long.yaml, read from
# runs/recon-firenet-long/model.safetensors through data.recon_weights) instead of the shipped one.
# Not a TrainConfig: scripts/results_table1.py reads it and evaluates the pre-trained weights.
row: baseline-pf-h5-fl
model: runs/table1/pretrain-full
right_input: recon
recon: firenet
recon_history: 5
recon_weights: runs/recon-firenet-long/model.safetensors
