# Table 1 row 'upper' (paper row): the upper bound on the chain of the other paper rows. Both views
# intensity (the right sensor's sharp gray frame), `pretrain-full` fine-tuned WITH ground truth on the
# target training split (the schedule of upper.yaml).
row:
  label: "upper (full pretrain)"
  recon: gray
  network: aanet
  losses: supervised
  features: shared
  parent: pretrain-full
  seeds: [0, 1, 2]
  paper_row: "upper"
  about: "upper bound: gray-gray input, `pretrain (full, longer)` fine-tuned with ground truth on the target train split"
  why:
    "not met": "The supervised bounds on the event inputs (the upper rows on FireNet, E2VID and the voxel grid: ground truth on the same input) say how much of the gap to this row is the input's: where all* ends close to its input's bound, the event input as a CPU-size net reads it (50 ms of events, or their reconstruction), not the self-supervised losses, is what falls short of a sharp intensity view. The paper's nets are GPU-scale and trained far longer."
    met: "The self-supervised losses bring the best event input within the goal of this bound."
name: table1-upper-pf
mode: supervised
data:
  train_dir: data/synth-target-train-small
  val_dir: data/synth-target-val
  val_max_samples: 16
  right_input: gray
  crop: [96, 128]
  batch_size: 4
  workers: 0
init_from:
  path: runs/table1/pretrain-full/seed0/model.safetensors
  split_features: false
optimizer:
  lr: 0.0003
  schedule: cosine
  grad_clip: 10.0
steps: 500
checkpoint_every: 100
eval_every: 100
log_every: 20
seed: 0
device: cpu
threads: 1
tensorboard: false
progress: false
