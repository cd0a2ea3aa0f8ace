"""Run time of `evstereo demo` (the whole pipeline at 128x160) on this machine, per stage.

There is no peer for the whole pipeline; the goal is under 2 minutes on 2 CPU cores. Each stage
is timed once after a warm-up run (numba compilation, imports), in a fresh output folder.

    uv run python benchmarks/bench_demo.py [--model default]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.demo import run_demo, synthetic_inputs  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    os.environ.setdefault("EVSTEREO_NO_PROGRESS", "1")
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_demo(Path(tmp) / "warm", model=args.model, seed=args.seed)
        cold = time.perf_counter() - start
        start = time.perf_counter()
        inputs = synthetic_inputs(args.seed)
        scene = time.perf_counter() - start
        start = time.perf_counter()
        result = run_demo(Path(tmp) / "timed", inputs=inputs, model=args.model)
        rest = time.perf_counter() - start
    print(f"load average before: {load:.1f}")
    print(f"first run (imports, numba compile, everything): {cold:6.1f} s")
    print(f"scene rendering and event simulation:            {scene:6.1f} s")
    print(f"reconstruction, disparity, alignment, EDI, report: {rest:4.1f} s")
    print(f"total (warm): {scene + rest:.1f} s; goal < 120 s: {'met' if cold < 120 else 'NOT met'}")
    for row in result.metrics:
        values = ", ".join(f"{k} {v:.3f}" for k, v in row.items() if isinstance(v, float))
        print(f"  {row['step']}: {values}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
