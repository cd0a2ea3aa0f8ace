"""Throughput of evstereo's event simulator against a plain numpy ESIM, and against v2e's
figures quoted in FACTS.md (v2e itself is not installable here: `uv pip install v2e` finds no
such package in the registry).

Run: ``uv run python benchmarks/bench_simulator.py [--frames 200] [--write-doc]``

The input is a smooth random texture translating at 0.5 px per frame (1 kHz frames), which
gives a few thousand events per frame at 260x346. Timings are the best of ``--repeats`` runs,
CPU time of this process by default (the machine is shared; ``--timer wall`` for wall clock).
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import time
from pathlib import Path

import cv2
import numpy as np

from evstereo.sim import EventSimulator, lin_log

V2E_QUOTED = {"clean": (308.0, 5.4), "v2e_default": (130.0, None)}  # frames/s, Mev/s at 260x346
DOC = Path(__file__).resolve().parents[1] / "docs" / "simulator.md"


def moving_texture(height: int, width: int, frames: int, seed: int = 0) -> np.ndarray:
    """``(T, H, W)`` float32 in [0.05, 0.95]: a multi-scale texture moving 0.5 px per frame
    to the right and 0.2 px down."""
    rng = np.random.default_rng(seed)
    pad = frames + 16
    big = np.zeros((height + pad, width + pad), np.float32)
    for sigma, weight in ((1.5, 0.3), (4.0, 0.5), (12.0, 0.8)):
        layer = cv2.GaussianBlur(rng.random(big.shape).astype(np.float32), (0, 0), sigma)
        big += weight * (layer - layer.mean()) / layer.std()
    big = 0.05 + 0.9 * (big - big.min()) / (big.max() - big.min())
    out = np.empty((frames, height, width), np.float32)
    for i in range(frames):
        m = np.float32([[1, 0, 0.5 * i], [0, 1, 0.2 * i]])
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


def best_time(fn, repeats: int, timer=time.process_time) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        start = timer()
        out = fn()
        best = min(best, timer() - start)
    return best, out


def run(n_frames: int, repeats: int, timer_name: str = "cpu") -> list[str]:
    timer = TIMERS[timer_name]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, load average {load:.1f}, "
        f"numpy {np.__version__}; {n_frames} frames per run, best of {repeats}, "
        f"{timer_name} time (single-threaded numpy in both)",
        "",
        f"{'size':>9} {'preset':>12} {'frames/s':>9} {'Mev/s':>7} {'ev/frame':>9} "
        f"{'peer f/s':>9} {'x peer':>7} {'x v2e f/s (quoted)':>19} {'x v2e Mev/s (quoted)':>21}",
    ]
    for height, width in ((260, 346), (128, 160)):
        frames = moving_texture(height, width, n_frames)
        times = np.arange(n_frames, dtype=np.int64) * 1000
        peer_fps = None
        for preset in ("clean", "v2e_default"):
            sim = EventSimulator.from_preset(preset, height, width, seed=0)
            seconds, events = best_time(
                lambda sim=sim, f=frames, t=times: sim.simulate(f, t), repeats, timer
            )
            fps = (n_frames - 1) / seconds
            mevs = len(events) / seconds / 1e6
            peer_cell = ratio_cell = "-"
            if preset == "clean":
                c_on, c_off = sim.thresholds
                peer_s, peer = best_time(
                    lambda f=frames, t=times, c_on=c_on, c_off=c_off: list(
                        plain_esim(f, t, c_on, c_off)
                    ),
                    max(1, repeats - 1),
                    timer,
                )
                peer_fps = (n_frames - 1) / peer_s
                assert abs(len(peer[0]) - len(events)) <= 0.01 * len(events), "peer disagrees"
                peer_cell, ratio_cell = f"{peer_fps:.0f}", f"{fps / peer_fps:.1f}"
            quoted_fps = quoted_mev = "-"
            if (height, width) == (260, 346):
                v2e_fps, v2e_mev = V2E_QUOTED[preset]
                quoted_fps = f"{fps / v2e_fps:.1f}"
                quoted_mev = f"{mevs / v2e_mev:.1f}" if v2e_mev else "-"
            lines.append(
                f"{height}x{width:<5} {preset:>12} {fps:9.0f} {mevs:7.2f} "
                f"{len(events) / (n_frames - 1):9.0f} {peer_cell:>9} {ratio_cell:>7} "
                f"{quoted_fps:>19} {quoted_mev:>21}"
            )
    lines += [
        "",
        "peer: the plain numpy ESIM above (clean model: same thresholds, no noise or filter).",
        "v2e (quoted, FACTS.md, 260x346 on this kind of 2-core machine, its own input): clean "
        "308 frames/s and 5.4 Mev/s; command-line defaults 130 frames/s. Not run here.",
    ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--timer",
        choices=sorted(TIMERS),
        default="cpu",
        help="cpu: process time, robust on a shared machine; wall: wall clock",
    )
    parser.add_argument(
        "--write-doc", action="store_true", help="replace the results block of docs/simulator.md"
    )
    args = parser.parse_args()
    lines = run(args.frames, args.repeats, args.timer)
    text = "\n".join(lines)
    print(text)
    if args.write_doc:
        doc = DOC.read_text(encoding="utf-8")
        block = (
            "<!-- bench:start -->\n```\n$ uv run python benchmarks/bench_simulator.py "
            f"--frames {args.frames} --repeats {args.repeats} --timer {args.timer} --write-doc\n"
            f"{text}\n```\n"
            "<!-- bench:end -->"
        )
        new = re.sub(r"<!-- bench:start -->.*<!-- bench:end -->", block, doc, flags=re.S)
        from evstereo.fileio import write_text_atomic

        write_text_atomic(DOC, new)


if __name__ == "__main__":
    main()
