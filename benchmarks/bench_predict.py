"""Wall time of `evstereo predict` on a 250x370 pair, beside `python -c "import torch"`.

The goal is at most 10 s per prediction on a warm machine (files cached, one warm-up run). Both
commands run as fresh processes, interleaved, ``--repeats`` times each; the script prints each
one's median and their ratio (predict / import torch), which is what to compare across machines.
The pair is a random-texture left image and 200 000 random events of a 250x370 sensor (the
timing does not depend on what they show).

    uv run python benchmarks/bench_predict.py [--model default] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.events import write  # noqa: E402
from evstereo.testing import random_events  # noqa: E402
from evstereo.viz import save_png  # noqa: E402

HEIGHT, WIDTH = 250, 370


def write_pair(folder: Path, seed: int) -> tuple[Path, Path]:
    """A random 250x370 RGB left image and events on the same sensor, written to ``folder``."""
    rng = np.random.default_rng(seed)
    left = folder / "left.png"
    save_png(left, rng.random((HEIGHT, WIDTH, 3)).astype(np.float32))
    events = folder / "events.h5"
    write(random_events(rng, n=200_000, height=HEIGHT, width=WIDTH, span_us=100_000), events)
    return left, events


def timed(command: list[str]) -> float:
    """Wall seconds of one run of ``command`` (which must succeed)."""
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, text=True)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = {**os.environ, "EVSTEREO_NO_PROGRESS": "1"}
    os.environ.update(env)
    evstereo = str(Path(sys.executable).with_name("evstereo"))
    with tempfile.TemporaryDirectory() as tmp:
        left, events = write_pair(Path(tmp), args.seed)
        out = Path(tmp) / "disparity.npy"
        predict = [evstereo, "predict", "--left", str(left), "--events", str(events)]
        predict += ["--out", str(out), "--model", args.model]
        torch_only = [sys.executable, "-c", "import torch"]
        timed(predict)  # warm-up: file caches, numba's on-disk cache
        timed(torch_only)
        predict_s, torch_s = [], []
        for _ in range(max(1, args.repeats)):
            predict_s.append(timed(predict))
            torch_s.append(timed(torch_only))
        shape = np.load(out).shape
    p, t = statistics.median(predict_s), statistics.median(torch_s)
    print(f"evstereo predict --model {args.model} on a {HEIGHT}x{WIDTH} pair (output {shape}):")
    print(f"  predict        median {p:6.2f} s  runs {', '.join(f'{s:.2f}' for s in predict_s)}")
    print(f"  import torch   median {t:6.2f} s  runs {', '.join(f'{s:.2f}' for s in torch_s)}")
    print(f"  ratio predict / import torch: {p / t:.2f} (goal: predict <= 10 s warm)")
    print(f"  load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
