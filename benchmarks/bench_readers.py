"""Reader speed: real AEDAT4 / EVT2 / EVT3 files with every installed decoder, and a DSEC-layout
file of synthetic events read whole and by a 50 ms window.

Run by hand (prints a table; paste it into docs/formats.md with the command):

    uv run python benchmarks/bench_readers.py [--repeats 5] [--events 10000000]

Times are the best of ``--repeats`` reads after one warm-up read (the warm-up also pays each
decoder's import). Ratios compare decoders of one file measured in the same run.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from evstereo.events import Events
from evstereo.events.io import DsecEventsFile, read, write_dsec
from evstereo.events.io import aedat4 as aedat4_module
from evstereo.events.io import prophesee as prophesee_module

DATA = Path(
    os.environ.get("EVSTEREO_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)
MODULES = {"dv_processing": "dv_processing"}


def best_seconds(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    result = fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), result


def installed(decoder: str) -> bool:
    return importlib.util.find_spec(MODULES.get(decoder, decoder)) is not None


def bench_vendor(repeats: int) -> list[tuple[str, str, int, float]]:
    rows = []
    files = [
        ("sample.aedat4", list(aedat4_module.DECODERS)),
        ("evt3_sample.raw", list(prophesee_module.DECODERS)),
        ("evt2_sample.raw", list(prophesee_module.DECODERS)),
    ]
    for name, decoders in files:
        path = DATA / "real-events" / name
        if not path.is_file():
            print(f"skip {name}: {path} is absent")
            continue
        for decoder in decoders:
            if not installed(decoder):
                print(f"skip {name} with {decoder}: not installed")
                continue
            seconds, ev = best_seconds(lambda p=path, d=decoder: read(p, decoder=d), repeats)
            rows.append((name, decoder, len(ev), seconds))  # type: ignore[arg-type]
    return rows


def import_seconds(decoder: str) -> float:
    """Wall time of a fresh interpreter importing the decoder's module, less a bare start."""
    module = MODULES.get(decoder, decoder)

    def run(code: str) -> float:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        return time.perf_counter() - start

    return run(f"import {module}") - run("pass")


def bench_dsec(n_events: int, repeats: int) -> list[tuple[str, str, int, float]]:
    rng = np.random.default_rng(0)
    span_us = max(1, n_events // 10)  # 10 Mev/s: 1 s for 1e7 events
    ev = Events(
        x=rng.integers(0, 640, n_events, dtype=np.uint16),
        y=rng.integers(0, 480, n_events, dtype=np.uint16),
        t=np.sort(rng.integers(0, span_us, n_events)).astype(np.int64) + 1_000_000,
        p=rng.choice(np.array([-1, 1], dtype=np.int8), n_events),
        height=480,
        width=640,
    )
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "synthetic.h5"
        start = time.perf_counter()
        write_dsec(ev, path)
        write_s = time.perf_counter() - start
        rows.append(("dsec synthetic", "write (blosc lz4)", n_events, write_s))
        seconds, whole = best_seconds(lambda: read(path), repeats)
        rows.append(("dsec synthetic", "read whole", len(whole), seconds))  # type: ignore[arg-type]
        t0 = ev.t_start_us + span_us // 2

        def window() -> Events:
            with DsecEventsFile(path) as f:
                return f.read(t0, t0 + 50_000)

        seconds, part = best_seconds(window, repeats)
        rows.append(("dsec synthetic", "read 50 ms window", len(part), seconds))  # type: ignore[arg-type]
        print(f"dsec file size: {path.stat().st_size / 1e6:.1f} MB for {n_events:,} events")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--events", type=int, default=10_000_000)
    args = parser.parse_args()
    rows = bench_vendor(args.repeats) + bench_dsec(args.events, args.repeats)
    decoders = sorted({r for name, r, _, _ in rows if not name.startswith("dsec")})
    print()
    print("| decoder | import time in a fresh interpreter (s) |")
    print("|---|---:|")
    for decoder in decoders:
        print(f"| {decoder} | {import_seconds(decoder):.2f} |")
    fastest: dict[str, dict[str, float]] = {}
    for name, reader, _, seconds in rows:
        fastest.setdefault(name, {})[reader] = seconds
    print()
    print(
        f"| file | reader | events | best of {args.repeats} (ms) | Mev/s | time vs other decoders |"
    )
    print("|---|---|---:|---:|---:|---|")
    for name, reader, n, seconds in rows:
        others = {k: v for k, v in fastest[name].items() if k != reader}
        ratios = (
            ", ".join(f"{seconds / v:.2f}x {k}" for k, v in others.items())
            if not name.startswith("dsec")
            else ""
        )
        print(
            f"| {name} | {reader} | {n:,} | {seconds * 1e3:.1f} | {n / seconds / 1e6:.1f} | "
            f"{ratios} |"
        )


if __name__ == "__main__":
    main()
