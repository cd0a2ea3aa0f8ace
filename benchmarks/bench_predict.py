"""Wall time of `evstereo predict` on a 250x370 pair, beside `python -c "import torch"`.

The goal is at most 10 s per prediction on a warm machine (files cached, one warm-up run). The
commands run as fresh processes, interleaved, ``--repeats`` times each; the script prints each
one's median and its ratio to ``import torch``, which is what to compare across machines. The
second model by default is the first guided by SGBM's matches (``default+guided``: two SGBM
passes more). The pair is a random-texture left image and 200 000 random events of a 250x370
sensor (the timing does not depend on what they show).

    uv run python benchmarks/bench_predict.py [--models default,default+guided] [--repeats 3]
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
    parser.add_argument("--models", default="default,default+guided")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    env = {**os.environ, "EVSTEREO_NO_PROGRESS": "1"}
    os.environ.update(env)
    evstereo = str(Path(sys.executable).with_name("evstereo"))
    with tempfile.TemporaryDirectory() as tmp:
        left, events = write_pair(Path(tmp), args.seed)
        out = Path(tmp) / "disparity.npy"
        predict = [evstereo, "predict", "--left", str(left), "--events", str(events)]
        commands = {m: [*predict, "--out", str(out), "--model", m] for m in models}
        commands["import torch"] = [sys.executable, "-c", "import torch"]
        for command in commands.values():  # warm-up: file caches, numba's on-disk cache
            timed(command)
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(max(1, args.repeats)):
            for name, command in commands.items():
                times[name].append(timed(command))
        shape = np.load(out).shape
    medians = {name: statistics.median(t) for name, t in times.items()}
    torch_s = medians["import torch"]
    print(f"evstereo predict on a {HEIGHT}x{WIDTH} pair (output {shape}):")
    for name, runs in times.items():
        label = name if name == "import torch" else f"--model {name}"
        print(f"  {label:26s} median {medians[name]:6.2f} s  runs "
              f"{', '.join(f'{s:.2f}' for s in runs)}")  # fmt: skip
    for name in models:
        print(f"  ratio {name} / import torch: {medians[name] / torch_s:.2f} "
              "(goal: predict <= 10 s warm)")  # fmt: skip
    print(f"  load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
