"""Throughput of evstereo's event simulator (numba and numpy backends) against a plain numpy
ESIM measured in the same run, and against v2e's figures measured earlier (v2e itself is not
installable here: `uv pip install v2e` finds no such package in the registry).

Run: ``uv run python benchmarks/bench_simulator.py [--frames 200] [--repeats 8] [--write-doc]``

The input is a smooth random multi-scale texture translating by ``--speed`` px per frame
(default 2.5 right, 1 down; 1 kHz frames) with standard deviation ``--contrast`` (0.12),
sampled inside a larger texture so no border enters the view. At 260x346 it gives about 17.5k
events per frame with the ``clean`` preset, the rate of v2e's quoted measurement (5.4 Mev/s at
308 frames/s). The numba backend is timed on every core this process may use (``--threads``)
and on one thread; the rows of a preset are checked to give the same bytes. Each row is
warmed up for ``--warm-up`` seconds of untimed runs (the steady state of a long job: a fresh
process's first seconds are slower), then timed as the best and the median of ``--repeats``
runs of wall-clock time (``--timer cpu`` for this process's CPU time, which sums the threads);
the load average is printed before and after. The numba kernels' first-call compile time is
measured in a subprocess with an empty cache.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from evstereo.sim import EventSimulator, lin_log, threaded

V2E_QUOTED = {"clean": (308.0, 5.4), "v2e_default": (130.0, None)}  # frames/s, Mev/s at 260x346
DOC = Path(__file__).resolve().parents[1] / "docs" / "simulator.md"


def moving_texture(
    height: int,
    width: int,
    frames: int,
    speed_px: float = 2.5,
    contrast: float = 0.12,
    seed: int = 0,
) -> np.ndarray:
    """``(T, H, W)`` float32 in [0.05, 0.95]: a multi-scale texture (mean 0.5, standard
    deviation ``contrast``) moving ``speed_px`` per frame to the right and ``0.4 speed_px``
    down, always sampled inside the texture."""
    rng = np.random.default_rng(seed)
    pad = int(np.ceil(speed_px * frames)) + 16
    big = np.zeros((height + pad, width + pad), np.float32)
    for sigma, weight in ((1.5, 0.3), (4.0, 0.5), (12.0, 0.8)):
        layer = cv2.GaussianBlur(rng.random(big.shape).astype(np.float32), (0, 0), sigma)
        big += weight * (layer - layer.mean()) / layer.std()
    # contrast by the standard deviation, not the range: the same statistics (and event
    # rate) whatever the texture's size, i.e. the number of frames
    big = np.clip(0.5 + contrast * big / big.std(), 0.05, 0.95)
    out = np.empty((frames, height, width), np.float32)
    for i in range(frames):
        m = np.float32([[1, 0, -(8 + speed_px * i)], [0, 1, -(8 + 0.4 * speed_px * i)]])
        out[i] = cv2.warpAffine(big, m, (width, height), flags=cv2.INTER_LINEAR)
    return out


def plain_esim(frames: np.ndarray, times_us: np.ndarray, c_on: np.ndarray, c_off: np.ndarray):
    """The straightforward reference: per frame, loop over crossing rounds (one event per
    crossing pixel per round, as ESIM's public code steps through a pixel's crossings), then
    sort everything by time. Returns (x, y, t, p)."""
    log = lin_log(frames[0]).astype(np.float64)
    ref = log.copy()
    xs, ys, ts, ps = [], [], [], []
    for i in range(1, len(frames)):
        new = lin_log(frames[i]).astype(np.float64)
        t0, dt = float(times_us[i - 1]), float(times_us[i] - times_us[i - 1])
        while True:
            diff = new - ref
            on, off = diff >= c_on, diff <= -c_off
            crossing = on | off
            if not crossing.any():
                break
            yy, xx = np.nonzero(crossing)
            pol = np.where(on[yy, xx], 1, -1)
            step = np.where(pol > 0, c_on[yy, xx], -c_off[yy, xx])
            level = ref[yy, xx] + step
            denom = new[yy, xx] - log[yy, xx]
            frac = np.where(denom != 0, (level - log[yy, xx]) / np.where(denom == 0, 1, denom), 1)
            ts.append(np.rint(t0 + dt * np.clip(frac, 0, 1)).astype(np.int64))
            xs.append(xx)
            ys.append(yy)
            ps.append(pol)
            ref[yy, xx] = level
        log = new
    t = np.concatenate(ts)
    order = np.argsort(t, kind="stable")
    return (np.concatenate(a)[order] for a in (xs, ys, [t], ps))


TIMERS = {"cpu": time.process_time, "wall": time.perf_counter}


def best_time(fn, repeats: int, timer=time.process_time) -> tuple[float, float, object]:
    """``(best, median, output)`` seconds of ``repeats`` calls of ``fn``."""
    seconds, out = [], None
    for _ in range(repeats):
        start = timer()
        out = fn()
        seconds.append(timer() - start)
    return min(seconds), float(np.median(seconds)), out


def warm_up(fn, seconds: float) -> None:
    """Call ``fn`` for ``seconds`` (at least once): kernels loaded, buffers grown, and the
    first touches of a fresh process's memory done (the kernel's huge-page compaction makes
    the first seconds of a process slower, most of all on several threads)."""
    end = time.perf_counter() + seconds
    fn()
    while time.perf_counter() < end:
        fn()


COMPILE_SNIPPET = """
import time, numpy as np
t = time.perf_counter()
from evstereo.sim import EventSimulator
f = np.random.default_rng(0).random((3, 8, 8)).astype(np.float32)
for preset in ("clean", "v2e_default"):
    EventSimulator.from_preset(preset, 8, 8).simulate(f, np.arange(3) * 1000)
print(time.perf_counter() - t)
"""


def compile_seconds() -> tuple[float, float]:
    """Wall seconds of import + first simulate (both kinds of settings) in a fresh process:
    with an empty numba cache (compiling), then with that cache (loading)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        runs = [
            float(
                subprocess.run(
                    [sys.executable, "-c", COMPILE_SNIPPET],
                    env=env,
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout.split()[-1]
            )
            for _ in range(2)
        ]
    return runs[0], runs[1]


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def run(
    n_frames: int,
    repeats: int,
    timer_name: str = "wall",
    speed_px: float = 2.5,
    contrast: float = 0.12,
    threads: int | None = None,
    warm_s: float = 4.0,
) -> list[str]:
    timer = TIMERS[timer_name]
    threads = threads or threaded.available_cores()
    load_before = _load()
    compiled_s, cached_s = compile_seconds()
    rows, goal = [], None
    variants = [("numba", threads), ("numba", 1), ("numpy", 1)]
    if threads == 1:
        variants = variants[1:]
    for height, width in ((260, 346), (128, 160)):
        frames = moving_texture(height, width, n_frames, speed_px, contrast)
        times = np.arange(n_frames, dtype=np.int64) * 1000
        peer_fps = None
        for preset in ("clean", "v2e_default"):
            first = None
            for backend, n_threads in variants:
                sim = EventSimulator.from_preset(
                    preset, height, width, seed=0, backend=backend, threads=n_threads
                )
                warm_up(lambda sim=sim, f=frames, t=times: sim.simulate(f, t), warm_s)
                seconds, median_s, events = best_time(
                    lambda sim=sim, f=frames, t=times: sim.simulate(f, t), repeats, timer
                )
                key = events.to_structured().tobytes()
                first = first or key
                assert key == first, f"{preset}: {backend} on {n_threads} threads differs"
                fps = (n_frames - 1) / seconds
                mevs = len(events) / seconds / 1e6
                if preset == "clean" and peer_fps is None:
                    c_on, c_off = sim.thresholds
                    peer_s, _, peer = best_time(
                        lambda f=frames, t=times, c_on=c_on, c_off=c_off: list(
                            plain_esim(f, t, c_on, c_off)
                        ),
                        max(1, repeats - 2),
                        timer,
                    )
                    peer_fps = (n_frames - 1) / peer_s
                    assert abs(len(peer[0]) - len(events)) <= 0.01 * len(events), "peer disagrees"
                quoted_fps = quoted_mev = "-"
                if (height, width) == (260, 346):
                    v2e_fps, v2e_mev = V2E_QUOTED[preset]
                    quoted_fps = f"{fps / v2e_fps:.1f}"
                    quoted_mev = f"{mevs / v2e_mev:.1f}" if v2e_mev else "-"
                    if preset == "clean" and goal is None:  # the first row: all threads
                        goal = (fps / v2e_fps, mevs / v2e_mev, seconds / median_s * fps / v2e_fps)
                peer_cell = f"{fps / peer_fps:.1f}" if preset == "clean" else "-"
                rows.append(
                    f"{height}x{width:<5} {preset:>12} {backend:>7} {n_threads:>7} {fps:9.0f} "
                    f"{(n_frames - 1) / median_s:8.0f} {mevs:7.2f} "
                    f"{len(events) / (n_frames - 1):9.0f} {peer_cell:>7} "
                    f"{quoted_fps:>19} {quoted_mev:>21}"
                )
        rows.append(
            f"{height}x{width:<5} {'clean':>12} {'peer':>7} {1:>7} {peer_fps:9.0f} {'-':>8} "
            f"{len(peer[0]) / peer_s / 1e6:7.2f} {len(peer[0]) / (n_frames - 1):9.0f} "
            f"{'1.0':>7} {'-':>19} {'-':>21}"
        )
    lines = [
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average {load_before:.1f} "
        f"before / {_load():.1f} after, numpy {np.__version__}; {n_frames} frames per run "
        f"({speed_px} px/frame, contrast {contrast}), {warm_s:g} s of warm-up per row, then best "
        f"and median of {repeats}, {timer_name} time",
        f"numba first use (import + both kinds of settings, fresh process): {compiled_s:.1f} s "
        f"compiling into an empty cache, {cached_s:.1f} s loading from the cache",
        "",
        f"{'size':>9} {'preset':>12} {'backend':>7} {'threads':>7} {'frames/s':>9} {'median':>8} "
        f"{'Mev/s':>7} "
        f"{'ev/frame':>9} {'x peer':>7} {'x v2e f/s (quoted)':>19} {'x v2e Mev/s (quoted)':>21}",
        *rows,
        "",
        "frames/s, Mev/s and the ratios: the best run; median: frames/s of the median run.",
        "peer: the plain numpy ESIM above, measured in this run (clean model: same thresholds,",
        "no noise or filter). Per preset, every row of evstereo gave the same events, byte for",
        "byte (checked). v2e: QUOTED, not run (not installable here): measured earlier, 260x346 on",
        "this kind of 2-core machine, its own input: clean 308 frames/s and 5.4 Mev/s (~17.5k",
        "events/frame); command-line defaults 130 frames/s. 10x v2e = 3080 frames/s and 54 Mev/s.",
        f"goal 10x v2e (clean, 260x346, numba on {threads} threads, {timer_name} time, against "
        f"the quoted figures): {goal[0]:.1f}x "
        f"frames/s, {goal[1]:.1f}x Mev/s -> "
        + ("reached" if min(goal[:2]) >= 10 else "NOT reached")
        + f" in the best run; the median run: {goal[2]:.1f}x frames/s",
    ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=8)
    parser.add_argument("--speed", type=float, default=2.5, help="texture motion, px/frame")
    parser.add_argument("--contrast", type=float, default=0.12, help="texture std (0..1 scale)")
    parser.add_argument(
        "--timer",
        choices=sorted(TIMERS),
        default="wall",
        help="wall: wall clock (the throughput of all threads); cpu: this process's CPU time",
    )
    parser.add_argument(
        "--threads", type=int, default=None, help="numba threads (default: the usable cores)"
    )
    parser.add_argument(
        "--warm-up", type=float, default=4.0, help="seconds of untimed runs before each row"
    )
    parser.add_argument(
        "--write-doc", action="store_true", help="replace the results block of docs/simulator.md"
    )
    args = parser.parse_args()
    lines = run(
        args.frames, args.repeats, args.timer, args.speed, args.contrast, args.threads, args.warm_up
    )
    text = "\n".join(lines)
    print(text)
    if args.write_doc:
        doc = DOC.read_text(encoding="utf-8")
        block = (
            "<!-- bench:start -->\n```\n$ uv run python benchmarks/bench_simulator.py "
            f"--frames {args.frames} --repeats {args.repeats} --timer {args.timer} "
            + (f"--threads {args.threads} " if args.threads else "")
            + f"--speed {args.speed} --contrast {args.contrast} --write-doc\n"
            f"{text}\n```\n"
            "<!-- bench:end -->"
        )
        new = re.sub(r"<!-- bench:start -->.*<!-- bench:end -->", block, doc, flags=re.S)
        from evstereo.fileio import write_text_atomic

        write_text_atomic(DOC, new)


if __name__ == "__main__":
    main()
