"""Throughput of `evstereo predict-recording` (evstereo.recording.predict_recording) against
single-pair prediction and the stereo net's forward pass alone, measured in the same run.

A synthetic recording at 260x346 (the DAVIS346 size): ``--frames`` random RGB frames at 20 Hz and
a DSEC-layout events file with ``--rate`` events per second (uniform random), written to a
temporary folder. Rows:

- recording: :func:`predict_recording` over the whole recording (one process, model loaded once,
  16-bit PNG per frame, a preview), frames/s after the first frame, and the median frame;
- the same with ``stream=True`` (``--stream``) for a model with a reconstructor: the
  reconstructor's state carried from frame to frame, one window a frame;
- its parts, per frame, timed on the same frames in interleaved rounds: reading the left PNG,
  reading the window's events, building the right input (the voxel grid, or the
  reconstruction through the model's history windows), the net's forward pass for ``D^l``
  (``StereoPipeline.left_disparity`` on prepared inputs, what the recording runs), writing the
  PNG and colouring; beside them, the two passes ``predict`` runs (``D^l`` and the mirrored pass
  for ``D^r``);
- peer: ``evstereo predict`` run once per frame as a user would without recordings (a new
  process each time: start-up, model load, one pair), on ``--peer-frames`` frames;
- the two recording rows again with ``precision="bfloat16"`` (``--precision bfloat16``: the net
  under bfloat16 autocast, the reconstructor in bfloat16), with the mean and largest difference
  of their disparity maps from the float32 rows' (the CPU's bfloat16 units are printed: without
  them bfloat16 is emulated and slower).

    uv run python benchmarks/bench_recording.py [--frames 24] [--threads 2] [--model default]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

HEIGHT, WIDTH, FRAME_US = 260, 346, 50_000
GOAL_FPS = 10.0


def write_recording(folder: Path, frames: int, rate_per_s: float, seed: int = 0) -> tuple:
    """``folder/left/*.png`` with ``timestamps.txt`` and ``folder/events.h5``."""
    from evstereo.events import Events, write
    from evstereo.viz import save_png

    rng = np.random.default_rng(seed)
    left = folder / "left"
    t_frames = 60_000 + FRAME_US * np.arange(frames, dtype=np.int64)
    for i in range(frames):
        save_png(left / f"{i:06d}.png", rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8))
    (left / "timestamps.txt").write_text("".join(f"{t}\n" for t in t_frames))
    end = int(t_frames[-1]) + 1
    n = int(rate_per_s * end / 1e6)
    events = Events(
        x=rng.integers(0, WIDTH, n),
        y=rng.integers(0, HEIGHT, n),
        t=np.sort(rng.integers(0, end, n)),
        p=rng.choice(np.array([-1, 1], np.int8), n),
        height=HEIGHT,
        width=WIDTH,
    )
    write(events, folder / "events.h5")
    return left, folder / "events.h5", t_frames


def time_parts(pipe, left: Path, events: Path, t_frames: np.ndarray, out: Path) -> dict:
    """Median seconds per frame of each stage, the stages interleaved frame by frame."""
    from evstereo.events.io import DsecEventsFile
    from evstereo.inputs.front_end import image_tensor
    from evstereo.viz import colorize_disparity, read_png, write_disparity_png

    window_us = round(pipe.inputs.window_ms * 1e3)
    history = pipe.inputs.recon_history
    parts: dict[str, list[float]] = {
        k: [] for k in ("read left PNG", "read events", "right input", "net, D^l", "write PNG")
    }
    parts["colour preview"] = []
    both_views: list[float] = []
    files = sorted(left.glob("*.png"))
    with DsecEventsFile(events) as source:
        for path, t in zip(files, t_frames, strict=True):
            marks = [time.perf_counter()]
            image = read_png(path)
            marks.append(time.perf_counter())
            stream = source.read(int(t) - window_us * (1 + history), int(t))
            marks.append(time.perf_counter())
            right = pipe.front_end.right_of_events(stream, t_end_us=int(t))
            marks.append(time.perf_counter())
            d_left = pipe.left_disparity(image_tensor(image, pipe.inputs.left_channels), right)
            d = d_left[0, 0].numpy()
            marks.append(time.perf_counter())
            write_disparity_png(out / path.name, d)
            marks.append(time.perf_counter())
            colorize_disparity(d, max_disp=float(pipe.max_disp_px))
            marks.append(time.perf_counter())
            for name, a, b in zip(parts, marks[:-1], marks[1:], strict=True):
                parts[name].append(b - a)
            start = time.perf_counter()  # what `predict` runs: D^l and the mirrored pass for D^r
            pipe.predict_batch(image_tensor(image, pipe.inputs.left_channels), right)
            both_views.append(time.perf_counter() - start)
    medians = {k: float(np.median(v[1:] or v)) for k, v in parts.items()}
    return medians, float(np.median(both_views[1:] or both_views))


def peer_seconds(model: str, left: Path, events: Path, t_frames, count: int, out: Path) -> list:
    """Wall seconds of ``evstereo predict`` in a fresh process per frame."""
    seconds = []
    env = dict(os.environ, EVSTEREO_NO_PROGRESS="1")
    for i in range(count):
        command = [
            sys.executable, "-c", "from evstereo.cli import run; run()", "predict", "--left", str(left / f"{i:06d}.png"),
            "--events", str(events), "--out", str(out / f"peer{i}.png"), "--model", model,
            "--t-end-us", str(int(t_frames[i])),
        ]  # fmt: skip
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, env=env)
        seconds.append(time.perf_counter() - start)
    return seconds


def disparity_difference(reference: Path, other: Path) -> tuple[float, float]:
    """Mean and largest absolute difference, px, of two runs' disparity PNGs (same names)."""
    from evstereo.viz import read_disparity_png

    diffs = [
        np.abs(read_disparity_png(path) - read_disparity_png(other / path.name))
        for path in sorted(reference.glob("*.png"))
        if (other / path.name).is_file() and not path.stem.startswith("preview")
    ]
    both = np.concatenate([d[np.isfinite(d)] for d in diffs])
    return float(both.mean()), float(both.max())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--peer-frames", type=int, default=2)
    parser.add_argument("--rate", type=float, default=2e6, help="events per second")
    parser.add_argument("--threads", type=int, default=2, help="torch threads")
    parser.add_argument("--model", default="default")
    args = parser.parse_args(argv)

    import torch

    from evstereo.devices import cpu_bfloat16_units
    from evstereo.pipeline import StereoPipeline
    from evstereo.recording import FolderRecording, predict_recording

    torch.set_num_threads(args.threads)
    load = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        left, events, t_frames = write_recording(folder, args.frames, args.rate)
        start = time.perf_counter()
        pipe = StereoPipeline.load(args.model, device="cpu")
        load_s = time.perf_counter() - start
        recording = FolderRecording(left, None, events)
        result = predict_recording(pipe, recording, folder / "out", preview="video")
        streamed = None
        if pipe.reconstructor is not None:  # the same, the reconstructor's state carried
            streamed = predict_recording(
                pipe, recording, folder / "streamed", preview="video", stream=True
            )
        fast = StereoPipeline.load(args.model, device="cpu", precision="bfloat16")
        fast_rows = [("bfloat16: predict-recording", False, folder / "out")]
        if streamed is not None:
            fast_rows.append(("bfloat16: predict-recording --stream", True, folder / "streamed"))
        fast_results = []
        for k, (name, stream, reference) in enumerate(fast_rows):
            out = folder / f"bf16-{k}"
            done = predict_recording(fast, recording, out, preview="none", stream=stream)
            fast_results.append((name, done.frames_per_s, disparity_difference(reference, out)))
        (folder / "parts").mkdir()
        parts, both_views_s = time_parts(pipe, left, events, t_frames, folder / "parts")
        peer = peer_seconds(args.model, left, events, t_frames, args.peer_frames, folder)
        preview = result.preview.name if result.preview is not None else "none"

    fps = result.frames_per_s
    median = float(np.median(result.seconds[1:]))
    net_fps = 1.0 / parts["net, D^l"]
    peer_fps = 1.0 / float(np.median(peer))
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, torch {torch.__version__} on "
        f"{args.threads} threads, load average before {load[0]:.1f} / after "
        f"{os.getloadavg()[0]:.1f}"
    )
    print(
        f"recording: {args.frames} frames {HEIGHT}x{WIDTH} at 20 Hz, {args.rate:.0e} events/s "
        f"(~{args.rate * pipe.inputs.window_ms / 1e3:.0f} per {pipe.inputs.window_ms:g} ms "
        f"window), model '{args.model}' ({pipe.describe()}), loaded in {load_s:.1f} s"
    )
    print("")
    print(f"{'row':<44} {'frames/s':>9} {'s/frame':>9} {'x peer':>7}")
    rows = [
        ("predict-recording, after the first frame", fps, 1.0 / fps),
        ("  its median frame", 1.0 / median, median),
    ]
    if streamed is not None:
        stream_fps = streamed.frames_per_s
        rows.append(("predict-recording --stream, after the first", stream_fps, 1 / stream_fps))
    rows += [
        ("net forward alone, D^l (median)", net_fps, parts["net, D^l"]),
        ("net forward, D^l and D^r as predict (median)", 1.0 / both_views_s, both_views_s),
        (f"peer: `evstereo predict` per frame ({len(peer)})", peer_fps, 1.0 / peer_fps),
    ]
    for name, rate, seconds in rows:
        print(f"{name:<44} {rate:>9.2f} {seconds:>9.3f} {rate / peer_fps:>7.1f}")
    for name, rate, _ in fast_results:
        print(f"{name:<44} {rate:>9.2f} {1 / rate:>9.3f} {rate / peer_fps:>7.1f}")
    print(f"bfloat16 units of this CPU: {cpu_bfloat16_units()}")
    for name, _, (mean_px, max_px) in fast_results:
        print(
            f"{name}: its disparity differs from float32's by {mean_px:.3f} px on "
            f"average ({max_px:.2f} px at most)"
        )
    print(f"first frame (start-up inside the loop): {result.seconds[0]:.2f} s; preview: {preview}")
    print("")
    print("median per frame of each stage (interleaved, same frames):")
    total = sum(parts.values())
    for name, seconds in parts.items():
        print(f"  {name:<18} {seconds * 1e3:8.1f} ms  {100 * seconds / total:5.1f} %")
    if streamed is not None:
        print(
            f"--stream: {stream_fps:.2f} frames/s, {stream_fps / fps:.1f}x the per-frame "
            "reconstruction (its accuracy: docs/results/streaming.md)"
        )
    verdict = "met" if fps >= GOAL_FPS else "NOT met"
    limit = max(parts, key=parts.get)
    print(
        f"goal >= {GOAL_FPS:g} frames/s after start-up: {verdict} ({fps:.2f}); the largest stage "
        f"is '{limit}' ({100 * parts[limit] / total:.0f} % of a frame): the net's forward alone "
        f"allows at most {net_fps:.2f} frames/s here"
    )
    recording_rows = [("predict-recording", fps)]
    if streamed is not None:
        recording_rows.append(("predict-recording --stream", stream_fps))
    best_name, best_fps = max(
        recording_rows + [(n, r) for n, r, _ in fast_results], key=lambda row: row[1]
    )
    print(
        f"fastest recording row: '{best_name}', {best_fps:.2f} frames/s: goal "
        f"{'met' if best_fps >= GOAL_FPS else 'NOT met'} with it"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
