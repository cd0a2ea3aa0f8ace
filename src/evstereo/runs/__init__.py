"""What every training run needs, below both trainers (the stereo nets' :mod:`evstereo.train` and
the reconstructors' :mod:`evstereo.recon.training`): checkpoints that resume to the same state
(:mod:`evstereo.runs.checkpoint`), the metrics log, TensorBoard and progress bar
(:mod:`evstereo.runs.logging`), and distributed set-up from torchrun's variables
(:mod:`evstereo.runs.distributed`). Nothing here imports a trainer."""
