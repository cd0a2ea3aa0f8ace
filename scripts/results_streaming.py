"""What carrying the reconstructor's state from frame to frame does to a reconstruction model.

A model with a reconstruction front end (the shipped ``default`` and ``firenet``) was trained
on reconstructions from the initial state through ``K`` history windows before each frame: ``K
+ 1`` reconstructor steps per frame. ``evstereo predict-recording`` can instead step the
reconstructor once per new window and keep its state (:class:`evstereo.inputs.RightStream`).
This script runs both over every sequence of the synthetic validation and test folders, frames
in time order, and writes ``docs/results/streaming.{md,json}``: EPE and bad-k of each way, a
constant at each frame's mean true disparity (the floor), and the right input's time per frame.

The rule, fixed before the first run: ``predict-recording`` streams by default when, on the
validation folder, the stream's EPE is at most 5 % above the per-frame EPE of the same model;
the test folder is read after that and chooses nothing.

A model given as ``NAME@bfloat16`` runs with ``precision="bfloat16"`` (``--precision bfloat16``
of ``predict-recording``): its rows say what bfloat16 costs in accuracy against the ground
truth; it takes no part in the choice.

    uv run python scripts/results_streaming.py [--models default,default@bfloat16] [--val DIR]
        [--test DIR]
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.data.synthetic import SyntheticStereo  # noqa: E402
from evstereo.eval.metrics import MetricsAccumulator  # noqa: E402
from evstereo.fileio import write_result_files  # noqa: E402
from evstereo.inputs import RightStream, image_tensor  # noqa: E402
from evstereo.pipeline import StereoPipeline  # noqa: E402
from evstereo.progress import track  # noqa: E402

STREAM_RULE = 1.05
"""Stream by default when the validation EPE streamed is at most this times the per-frame one."""


def events_before(dataset: SyntheticStereo, item: int, t_us: int, span_us: int):
    """The right events of ``[t - span_us, t)`` before sample ``item`` (empty before the
    sequence's start)."""
    import h5py

    from evstereo.events.io.dsec import DsecEventsFile

    seq, _ = dataset.samples[item]
    path = dataset.root / str(dataset.index["sequences"][seq]["file"])
    with h5py.File(path, "r") as f:
        return DsecEventsFile(f).read(max(t_us - span_us, 0), t_us)


def run_split(pipe: StereoPipeline, data_dir: Path) -> dict:
    """Per-frame and streamed figures of one model over one folder."""
    front = pipe.front_end
    span_us = round(front.inputs.window_ms * 1e3) * (1 + front.inputs.recon_history)
    dataset = SyntheticStereo(data_dir, window_ms=front.inputs.window_ms)
    ways = ("per_frame", "stream", "constant")
    acc = {way: MetricsAccumulator(max_disp_px=float(pipe.max_disp_px)) for way in ways}
    seconds = {"per_frame": 0.0, "stream": 0.0}
    stream = RightStream(front)
    sequence = None
    for i in track(range(len(dataset)), f"{data_dir.name}", total=len(dataset)):
        sample = dataset[i]
        if sample["sequence"] != sequence:
            sequence = sample["sequence"]
            stream.reset()
        t = int(sample["t_us"])
        events = events_before(dataset, i, t, span_us)
        left = image_tensor(sample["left"].permute(1, 2, 0).numpy(), pipe.inputs.left_channels)
        gt = sample["disparity_left"][0].numpy()
        start = time.perf_counter()
        right_frame = front.right_of_events(events, t_end_us=t)
        seconds["per_frame"] += time.perf_counter() - start
        start = time.perf_counter()
        right_stream = stream.right_at(events, t_end_us=t)
        seconds["stream"] += time.perf_counter() - start
        for way, right in (("per_frame", right_frame), ("stream", right_stream)):
            pred = pipe.left_disparity(left, right)[0, 0].cpu().numpy()
            acc[way].update(pred, gt, sequence=sequence)
        mean = float(np.nanmean(np.where(gt > 0, gt, np.nan)))
        acc["constant"].update(np.full_like(gt, mean), gt, sequence=sequence)
    frames = len(dataset)
    out = {"data_dir": str(data_dir), "frames": frames, "steps_stream": stream.steps}
    for way in ways:
        overall = acc[way].result()["overall"]
        out[way] = {k: overall[k] for k in ("epe", "bad1", "bad3")}
    for way, total in seconds.items():
        out[way]["right_input_s_per_frame"] = total / max(frames, 1)
    out["steps_per_frame"] = {
        "per_frame": 1 + front.inputs.recon_history,
        "stream": stream.steps / max(frames, 1),
    }
    return out


def page(result: dict) -> str:
    lines = [
        "<!-- written by scripts/results_streaming.py; do not edit by hand -->",
        "",
        "## Streaming the reconstruction across frames",
        "",
        f"`{result['script']}` ({result['machine']}, {result['seconds']:.0f} s).",
        "",
        "Each model reconstructs every frame's right input either `per_frame` (from the initial "
        "state through its history windows, as it was trained) or as a `stream` (the state kept "
        "from the frame before, stepped through the events since it: "
        "`evstereo.inputs.RightStream`). Frames in time order, sequence by sequence; the "
        "stream restarts at each sequence's first frame. `constant` is each frame's mean true "
        "disparity everywhere (the floor). EPE in pixels, bad-k in percent; right input time "
        "per frame on this 2-core machine."
        + (
            ' A model named `NAME@bfloat16` ran with `precision="bfloat16"` '
            "(`--precision bfloat16`); its rows choose nothing."
            if any("@" in model for model in result["models"])
            else ""
        ),
        "",
        "| model | split | frames | way | EPE | bad1 | bad3 | steps / frame | right input ms / frame |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for model, splits in result["models"].items():
        for split, r in splits.items():
            for way in ("per_frame", "stream", "constant"):
                row = r[way]
                steps = r["steps_per_frame"].get(way)
                ms = row.get("right_input_s_per_frame")
                lines.append(
                    f"| `{model}` | {split} | {r['frames']} | {way} | {row['epe']:.3f} | "
                    f"{100 * row['bad1']:.1f} | {100 * row['bad3']:.1f} | "
                    f"{'-' if steps is None else f'{steps:.2f}'} | "
                    f"{'-' if ms is None else f'{1e3 * ms:.0f}'} |"
                )
    lines += ["", "### The choice (validation figures only)", ""]
    for model, decision in result["decisions"].items():
        lines.append(f"- `{model}`: {decision}")
    return "\n".join(lines) + "\n"


def model_spec(name: str) -> tuple[str, str]:
    """``"default@bfloat16"`` -> ``("default", "bfloat16")``; no ``@``: float32."""
    model, _, precision = name.partition("@")
    return model, precision or "float32"


def decide(val: dict) -> tuple[bool, str]:
    ratio = val["stream"]["epe"] / val["per_frame"]["epe"]
    stream = ratio <= STREAM_RULE
    return stream, (
        f"validation EPE streamed / per frame = {ratio:.3f} "
        f"({'at most' if stream else 'above'} {STREAM_RULE}): "
        f"{'stream by default' if stream else 'per-frame by default'}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--models",
        default="default",
        help="comma-separated recon models, each NAME or NAME@bfloat16",
    )
    parser.add_argument("--val", type=Path, default=ROOT / "data" / "synth-target-val")
    parser.add_argument("--test", type=Path, default=ROOT / "data" / "synth-target-test")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    result: dict = {"models": {}, "decisions": {}, "stream_rule": STREAM_RULE}
    for name in [m.strip() for m in args.models.split(",")]:
        model, precision = model_spec(name)
        pipe = StereoPipeline.load(model, precision=precision)
        val = run_split(pipe, args.val)
        stream, decision = decide(val)
        result["decisions"][name] = decision
        if pipe.precision == "float32":  # bfloat16 rows choose nothing
            result["stream_by_default"] = result.get("stream_by_default", True) and stream
        result["models"][name] = {"validation": val, "test": run_split(pipe, args.test)}
        print(f"{name}: {decision}")
    given = argv if argv is not None else sys.argv[1:]
    result["script"] = ("uv run python scripts/results_streaming.py " + shlex.join(given)).strip()
    result["machine"] = f"Python {platform.python_version()}, {platform.machine()}"
    result["seconds"] = time.perf_counter() - start
    write_result_files(args.out, "streaming", result, page(result))
    print(f"wrote {args.out / 'streaming.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
