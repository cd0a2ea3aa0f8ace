"""Speed of `evstereo adapt` at a real rig's size (250x370 by default), against its peer: a
zero-shot prediction of the same model on the same input, timed interleaved in the same run.

The input is a smooth procedural texture (no real pair) with events of a horizontal pan. It
prints seconds per adaptation step (batch 2, `evstereo adapt`'s defaults, the input's
preparation and proxy labels included), the ratio to one prediction, and how many steps
fit into the 10-minute budget of `evstereo adapt --minutes 10` at that rate.

    uv run python benchmarks/bench_adapt.py [--height 250 --width 370 --steps 4 --model default]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from evstereo.pipeline import StereoPipeline  # noqa: E402
from evstereo.sim.moving_image import events_of_moving_image, trajectory  # noqa: E402
from evstereo.train.adapt import AdaptConfig, AdaptSample, adapt  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--height", type=int, default=250)
    parser.add_argument("--width", type=int, default=370)
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--model", default="default")
    args = parser.parse_args()
    os.environ.setdefault("EVSTEREO_NO_PROGRESS", "1")
    rng = np.random.default_rng(0)
    noise = rng.random((args.height, args.width)).astype(np.float32)
    right = cv2.GaussianBlur(noise, (0, 0), 2.0)
    right = (right - right.min()) / (right.max() - right.min()) * 0.8 + 0.1
    left = np.roll(right, 8, axis=1)
    path = trajectory("pan", args.height, args.width, duration_ms=300.0)
    events = events_of_moving_image(right, path, preset="clean", seed=0)
    t_end = int(path.t_us[-1]) + 1
    pipe = StereoPipeline.load(args.model)
    sample = AdaptSample(left, events, t_end)
    config = AdaptConfig(steps=args.steps, minutes=None)
    pipe.predict(left, events, t_end_us=t_end)  # warm-up
    adapt(pipe, [sample], AdaptConfig(steps=1, minutes=None), progress=False)  # warm-up
    step_s, predict_s = [], []
    for _ in range(args.rounds):  # interleaved: the load of a shared machine hits both
        t0 = time.perf_counter()
        pipe.predict(left, events, t_end_us=t_end)
        predict_s.append(time.perf_counter() - t0)
        result = adapt(pipe, [sample], config, progress=False)
        step_s.append(result.seconds / result.steps)
    step, predict = float(np.median(step_s)), float(np.median(predict_s))
    print(
        f"{args.height}x{args.width}, {args.model}, {torch.get_num_threads()} threads, load "
        f"{os.getloadavg()[0]:.1f}: adaptation step {step:.2f} s (batch {config.batch_size}, "
        f"{config.losses}, proxy {config.proxy}; preparation included), prediction "
        f"{predict:.2f} s, ratio {step / predict:.1f}; steps in 10 minutes: {int(600 // step)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
