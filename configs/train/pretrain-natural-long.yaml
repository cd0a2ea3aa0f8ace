# configs/train/pretrain-natural.yaml trained on: 6000 more steps on natural stereo pairs drawn
# on the fly, starting from that run's weights with the learning rate warmed up again and
# decayed by a cosine (9000 steps in all). Its own validation curve (64 generated pairs from
# seeds of their own) was still falling at the end of the 3000-step run.
#   uv run evstereo train --config configs/train/pretrain-natural-long.yaml --out runs/pretrain-natural-long
name: pretrain-natural-long
mode: supervised
data:
  generator: natural
  generator_val_samples: 64
  right_input: gray
  crop: [96, 128]
  batch_size: 4
  workers: 1
init_from:
  path: runs/pretrain-natural/model.safetensors
  split_features: false
optimizer:
  lr: 0.0005
  schedule: cosine
  warmup_steps: 100
  grad_clip: 10.0
steps: 6000
checkpoint_every: 100
eval_every: 500
log_every: 50
seed: 1
device: cpu
threads: 1
tensorboard: false
progress: false
