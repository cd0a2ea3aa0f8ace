"""Throughput of evstereo's event simulator (numba and numpy backends) against a plain numpy
ESIM measured in the same run, and against v2e: measured in the same run where its source can be
imported (``--v2e PATH``), otherwise its figures quoted from an earlier measurement on this kind
of machine (v2e is not on PyPI: ``uv pip install v2e`` finds no such package).

Run: ``uv run python benchmarks/bench_simulator.py [--frames 200] [--repeats 8] [--v2e PATH]
[--write-doc]``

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

A second table, other footage at 260x346: that texture, two pans over a procedural texture of
the scene generator (not this script's own), and a real photograph (scikit-image's ``coffee``)
panning, each given as float32 and as float64 frames, with both presets; each row is timed in
rounds interleaved with v2e's emulator on the same frames, both on one thread (torch's and
numba's), as this process's CPU time (on a shared machine the wall time of either swings with
the other jobs' load, and two threads can be slower than one), and the ratio is of the medians. The texture pan
is at about the event rate of the first table (~22k events a frame); the dense pan, at four
times that, shows how the ratio falls with the event rate.

v2e's emulator needs, besides this project's packages, ``screeninfo``, ``dv-processing``,
``engineering-notation`` and ``easygui``; ``--v2e`` names a checkout of its source (the folder
holding ``v2ecore``).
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

V2E_QUOTED = {"clean": (308.0, 5.4), "v2e_default": (130.0, None)}
"""v2e's frames/s and Mev/s at 260x346 on its own input, measured earlier on this kind of 2-core
machine (clean settings; its command-line defaults): the first table's reference."""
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
        "byte (checked). v2e in this table: QUOTED, not run, measured earlier at 260x346 on",
        "this kind of 2-core machine, its own input: clean 308 frames/s and 5.4 Mev/s (~17.5k",
        "events/frame); command-line defaults 130 frames/s. 10x v2e = 3080 frames/s and 54 Mev/s.",
        f"goal 10x v2e (clean, 260x346, numba on {threads} threads, {timer_name} time, against "
        f"the quoted figures): {goal[0]:.1f}x "
        f"frames/s, {goal[1]:.1f}x Mev/s -> "
        + ("reached" if min(goal[:2]) >= 10 else "NOT reached")
        + f" in the best run; the median run: {goal[2]:.1f}x frames/s",
    ]
    return lines


V2E_SETTINGS = {
    "clean": dict(sigma_thres=0.02, cutoff_hz=0.0, leak_rate_hz=0.0, shot_noise_rate_hz=0.0,
                  refractory_period_s=0.0),
    "v2e_default": dict(sigma_thres=0.03, cutoff_hz=300.0, leak_rate_hz=0.01,
                        shot_noise_rate_hz=0.001, refractory_period_s=0.0005),
}  # fmt: skip
"""v2e's emulator arguments of each preset (thresholds 0.2 ON and OFF in both)."""


def load_v2e(path: str | None):
    """v2e's ``EventEmulator`` class, or the reason it cannot be imported."""
    if path:
        sys.path.insert(0, str(Path(path).resolve()))
    try:
        import logging

        logging.getLogger("v2ecore").setLevel(logging.ERROR)
        from v2ecore.emulator import EventEmulator
    except Exception as exc:  # any import failure means: v2e cannot run here
        return None, f"{type(exc).__name__}: {exc}"
    return EventEmulator, ""


def v2e_run(emulator_class, preset: str, frames: np.ndarray, torch_threads: int) -> int:
    """Events v2e's emulator makes of ``frames`` (``(T, H, W)`` in [0, 1], 1 kHz), on CPU."""
    import torch

    torch.set_num_threads(torch_threads)
    emulator = emulator_class(
        pos_thres=0.2, neg_thres=0.2, device="cpu", seed=0, **V2E_SETTINGS[preset]
    )
    count = 0
    for i, frame in enumerate(frames):
        events = emulator.generate_events(frame.astype(np.float32) * 255.0, i * 1e-3)
        count += 0 if events is None else len(events)
    return count


def pan(image: np.ndarray, frames: int, speed_px: float, height: int, width: int) -> np.ndarray:
    """``(T, H, W)`` float32 views of ``image`` panning ``speed_px`` per frame to the right and
    ``0.3 speed_px`` down (bilinear, always inside the image)."""
    out = np.empty((frames, height, width), np.float32)
    for i in range(frames):
        m = np.float32([[1, 0, -(4 + speed_px * i)], [0, 1, -(4 + 0.3 * speed_px * i)]])
        out[i] = cv2.warpAffine(image, m, (width, height), flags=cv2.INTER_LINEAR)
    return out


def other_footage(frames: int, height: int = 260, width: int = 346) -> dict[str, np.ndarray]:
    """The second table's sequences, float32 in [0, 1]."""
    from evstereo.sim.textures import load_photo, luminance, procedural_texture

    texture = luminance(procedural_texture(np.random.default_rng(3), 1024, kind="blobs"))
    softer = np.clip(texture.mean() + 0.5 * (texture - texture.mean()), 0.0, 1.0)
    photo = luminance(load_photo("coffee"))  # (400, 600), linear radiance
    photo = cv2.resize(np.ascontiguousarray(photo), (700, 467), interpolation=cv2.INTER_LINEAR)
    return {
        "own texture": moving_texture(height, width, frames),
        # half the texture's contrast at 2 px/frame: ~22k events a frame
        "texture pan": pan(np.ascontiguousarray(softer, np.float32), frames, 2.0, height, width),
        "dense pan": pan(np.ascontiguousarray(texture), frames, 2.5, height, width),  # ~80k
        "photo pan": pan(np.clip(photo, 0.0, 1.0), frames, 1.0, height, width),
    }


def footage_table(
    n_frames: int,
    v2e_frames: int,
    repeats: int,
    v2e_path: str | None,
    warm_s: float,
) -> list[str]:
    """Rows of the second table (module docstring), interleaved with v2e where it runs."""
    emulator_class, why = load_v2e(v2e_path)
    sequences = other_footage(n_frames)
    times = np.arange(n_frames, dtype=np.int64) * 1000
    threads = v2e_threads = 1  # one thread each, CPU time: the fairest figure on a shared machine
    lines = [
        "",
        f"other footage at 260x346, evstereo numba on {threads} thread ({n_frames} frames a "
        + (
            f"run) against v2e measured in the same run (on CPU, torch on {v2e_threads} "
            f"thread, {v2e_frames} frames a run), interleaved, CPU time of this process, "
            f"medians of {repeats}:"
            if emulator_class is not None
            else f"run); v2e NOT run ({why}): against its quoted figures"
        ),
        f"{'footage':>12} {'input':>8} {'preset':>12} {'frames/s':>9} {'Mev/s':>7} "
        f"{'ev/frame':>9} {'v2e f/s':>8} {'v2e ev/frame':>12} {'x v2e f/s':>10}",
    ]
    worst = float("inf")
    for name, base in sequences.items():
        for dtype in (np.float32, np.float64):
            frames = base.astype(dtype)
            for preset in ("clean", "v2e_default"):
                sim = EventSimulator.from_preset(preset, *frames.shape[1:], seed=0, threads=threads)
                warm_up(lambda sim=sim, f=frames: sim.simulate(f, times), warm_s)
                ours, theirs, count, v2e_count = [], [], 0, 0
                for _ in range(repeats):
                    start = time.perf_counter()
                    count = len(sim.simulate(frames, times))
                    ours.append(time.perf_counter() - start)
                    if emulator_class is not None:
                        start = time.perf_counter()
                        v2e_count = v2e_run(
                            emulator_class, preset, frames[:v2e_frames], v2e_threads
                        )
                        theirs.append(time.perf_counter() - start)
                fps = (n_frames - 1) / float(np.median(ours))
                if emulator_class is not None:
                    v2e_fps = v2e_frames / float(np.median(theirs))
                    v2e_cells = f"{v2e_fps:8.0f} {v2e_count / v2e_frames:12.0f}"
                else:
                    v2e_fps = V2E_QUOTED[preset][0]
                    v2e_cells = f"{v2e_fps:8.0f} {'(quoted)':>12}"
                worst = min(worst, fps / v2e_fps)
                lines.append(
                    f"{name:>12} {np.dtype(dtype).name:>8} {preset:>12} {fps:9.0f} "
                    f"{count / (n_frames - 1) * fps / 1e6:7.2f} {count / (n_frames - 1):9.0f} "
                    f"{v2e_cells} {fps / v2e_fps:10.1f}"
                )
    lines.append(
        f"goal 10x v2e on every row of this table: lowest {worst:.1f}x -> "
        + ("reached" if worst >= 10 else "NOT reached")
    )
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
    parser.add_argument("--v2e", default=None, help="a checkout of v2e's source (holds v2ecore)")
    parser.add_argument("--v2e-frames", type=int, default=40, help="frames of each v2e run")
    parser.add_argument(
        "--footage-repeats", type=int, default=5, help="interleaved rounds of the second table"
    )
    args = parser.parse_args()
    lines = run(
        args.frames, args.repeats, args.timer, args.speed, args.contrast, args.threads, args.warm_up
    )
    lines += footage_table(
        args.frames,
        args.v2e_frames,
        args.footage_repeats,
        args.v2e,
        min(args.warm_up, 1.0),
    )
    text = "\n".join(lines)
    print(text)
    if args.write_doc:
        doc = DOC.read_text(encoding="utf-8")
        block = (
            "<!-- bench:start -->\n```\n$ uv run python benchmarks/bench_simulator.py "
            f"--frames {args.frames} --repeats {args.repeats} --timer {args.timer} "
            + (f"--threads {args.threads} " if args.threads else "")
            + f"--speed {args.speed} --contrast {args.contrast} "
            + ("--v2e V2E_CHECKOUT " if args.v2e else "")
            + f"--v2e-frames {args.v2e_frames} --footage-repeats {args.footage_repeats} "
            "--write-doc\n"
            f"{text}\n```\n"
            "<!-- bench:end -->"
        )
        new = re.sub(r"<!-- bench:start -->.*<!-- bench:end -->", block, doc, flags=re.S)
        from evstereo.fileio import write_text_atomic

        write_text_atomic(DOC, new)


if __name__ == "__main__":
    main()
