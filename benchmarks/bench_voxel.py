"""Voxel-grid speed: evstereo (numba, torch CPU) against tonic's ToVoxelGrid, same run, same events.

Random events on a 260x346 sensor (the DAVIS346 size), 5 bins, uniform times over 50 ms. The
implementations run in interleaved rounds (each once per round, so a shared machine's load falls
on all of them alike); each row gives the median and the best round, and the ratio of medians
to tonic's. The un-normalised evstereo grid does the same work as tonic's; the normalised one adds
E2VID's normalisation of the non-zero cells. Ratios are tonic's time over ours.

    uv run python benchmarks/bench_voxel.py                       # print
    uv run python benchmarks/bench_voxel.py --write-docs          # also update docs/representations.md
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.events import Events, to_voxel_grid, to_voxel_grid_torch  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402

HEIGHT, WIDTH, BINS, SPAN_US = 260, 346, 5, 50_000
DOC = ROOT / "docs" / "representations.md"
BEGIN, END = "<!-- bench_voxel:begin -->", "<!-- bench_voxel:end -->"


def random_stream(n: int, seed: int = 0) -> Events:
    rng = np.random.default_rng(seed)
    return Events(
        x=rng.integers(0, WIDTH, n, dtype=np.uint16),
        y=rng.integers(0, HEIGHT, n, dtype=np.uint16),
        t=np.sort(rng.integers(0, SPAN_US, n)).astype(np.int64),
        p=rng.choice(np.array([-1, 1], dtype=np.int8), n),
        height=HEIGHT,
        width=WIDTH,
    )


def interleaved_seconds(cases: list[tuple[str, Callable[[], object]]], repeats: int) -> dict:
    """``{name: [seconds, ...]}``: every case once per round, ``repeats`` rounds after one
    warm-up round (the cases see the same load from other jobs)."""
    for _, fn in cases:
        fn()  # warm-up (allocations, imports, compilation)
    times: dict[str, list[float]] = {name: [] for name, _ in cases}
    for _ in range(repeats):
        for name, fn in cases:
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return times


def time_size(n: int, repeats: int) -> list[str]:
    """Time every implementation on ``n`` events; one printed line each."""
    import torch
    from tonic.transforms import ToVoxelGrid

    tonic_grid = ToVoxelGrid(sensor_size=(WIDTH, HEIGHT, 2), n_time_bins=BINS)
    ev = random_stream(n)
    structured = ev.to_structured("signed")  # tonic's layout; signed p keeps OFF = -1
    tx, ty, tt, tp = (torch.from_numpy(a.astype(np.int64)) for a in (ev.x, ev.y, ev.t, ev.p))
    threads = torch.get_num_threads()

    def torch_cpu(num_threads: int) -> Callable[[], object]:
        def call() -> object:
            torch.set_num_threads(num_threads)
            try:
                return to_voxel_grid_torch(tx, ty, tt, tp, BINS, HEIGHT, WIDTH, normalize=False)
            finally:
                torch.set_num_threads(threads)

        return call

    cases: list[tuple[str, Callable[[], object]]] = [
        ("tonic ToVoxelGrid", lambda: tonic_grid(structured)),
        ("evstereo (numba)", lambda: to_voxel_grid(ev, BINS, normalize=False)),
        ("evstereo (numba), normalised", lambda: to_voxel_grid(ev, BINS, normalize=True)),
        (f"evstereo torch CPU {threads} thr", torch_cpu(threads)),
        ("evstereo torch CPU 1 thr", torch_cpu(1)),
    ]
    times = interleaved_seconds(cases, repeats)
    tonic_median = float(np.median(times[cases[0][0]]))
    lines = []
    for name, _ in cases:
        median = float(np.median(times[name]))
        lines.append(
            f"{n:>10.0e}  {name:<28} {median * 1e3:>9.1f} {min(times[name]) * 1e3:>8.1f} "
            f"{n / median / 1e6:>8.1f} {tonic_median / median:>10.2f}"
        )
    # Same convention check: tonic's B bins == the first B of our B + 1 bins.
    diff = np.abs(
        tonic_grid(structured)[:, 0] - to_voxel_grid(ev, BINS + 1, normalize=False)[:BINS]
    ).max()
    lines.append(f"{'':>10}  max |tonic(B) - ours(B+1)[:B]| = {diff:.2e}")
    return lines


def run(sizes: list[int], repeats: int) -> str:
    import torch

    lines = [
        f"sensor {HEIGHT}x{WIDTH}, {BINS} bins, median and best of {repeats} interleaved rounds "
        f"(half as many at >1e6 events); torch {torch.__version__}; load average before: "
        + " ".join(f"{v:.2f}" for v in os.getloadavg()),
        f"{'events':>10}  {'implementation':<28} {'median ms':>9} {'best ms':>8} {'Mev/s':>8} "
        f"{'tonic/ours':>10}",
    ]
    for n in sizes:
        lines += time_size(n, repeats if n <= 1_000_000 else max(2, repeats // 2))
    return "\n".join(lines)


def write_docs(output: str, command: str) -> None:
    text = DOC.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{DOC} lacks the markers {BEGIN} ... {END}")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    machine = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}"
    )
    block = (
        f"{BEGIN}\n`{command}` ({time.strftime('%Y-%m-%d')}, {machine}; a shared machine, "
        "figures measured under load from other jobs):\n\n"
        f"```\n{output}\n```\n{END}"
    )
    write_text_atomic(DOC, head + block + tail)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[1e6, 1e7])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write-docs", action="store_true", help=f"update {DOC.name}")
    args = parser.parse_args(argv)
    output = run([int(s) for s in args.sizes], args.repeats)
    print(output)
    if args.write_docs:
        shown = list(argv if argv is not None else sys.argv[1:])
        write_docs(output, "uv run python benchmarks/bench_voxel.py " + " ".join(shown))
        print(f"updated {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
