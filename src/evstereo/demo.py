"""The demo: the whole pipeline on a short recording, ending in an HTML report.

On a synthetic sequence made on the spot (or on a user's own rectified pair): reconstruct the
right view from its events, predict the disparity with the shipped ``default`` stereo model,
move the events into the intensity camera's view, deblur the left frame with the aligned events
(EDI), and write ``report.html`` with the pictures and, where ground truth exists, the metrics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evstereo.apps import (
    align_events,
    consistent_right_disparity,
    deblur,
    refine_right_disparity,
)
from evstereo.errors import WeightsError
from evstereo.eval.image_metrics import image_quality
from evstereo.eval.metrics import stereo_metrics
from evstereo.events import Events, read, to_voxel_grid, write
from evstereo.pipeline import StereoPipeline
from evstereo.progress import make_progress
from evstereo.recon import build
from evstereo.sim.dataset import SimConfig, simulate_sequence
from evstereo.viz import colorize_disparity, read_png, render_events, save_png, voxel_to_image
from evstereo.viz.report import Figure, write_report

WINDOW_MS = 50.0
"""The events window before the left frame that the stereo model and the pictures use."""
LR_CHECK_PX = 1.0
"""The left-right check (pixels) of the events used for the second deblurred frame."""


@dataclass(frozen=True)
class DemoInputs:
    """One rectified intensity-event pair.

    Attributes:
        left: ``(H, W, 3)`` float32 in [0, 1], the left frame given to the stereo model.
        events: the right camera's events on the same ``H`` x ``W`` rectified grid.
        t_us: the left frame's time, microseconds on the event clock.
        left_blurred: ``(H, W, 3)`` exposure-blurred left frame, or None (no deblurring).
        exposure_us: ``(start, end)`` of ``left_blurred``'s exposure.
        left_sharp: ``(H, W, 3)`` sharp frame at the exposure middle (ground truth), or None.
        disparity_left, disparity_right: ``(H, W)`` ground truth, NaN invalid, or None.
        right_gray: ``(H, W)`` the right sensor's true gray frame at ``t_us``, or None.
        source: what the pair is, for the report.
    """

    left: np.ndarray
    events: Events
    t_us: int
    left_blurred: np.ndarray | None = None
    exposure_us: tuple[int, int] | None = None
    left_sharp: np.ndarray | None = None
    disparity_left: np.ndarray | None = None
    disparity_right: np.ndarray | None = None
    right_gray: np.ndarray | None = None
    source: str = ""


@dataclass(frozen=True)
class DemoResult:
    """What :func:`run_demo` wrote and measured."""

    out_dir: Path
    report_path: Path
    events_path: Path
    images: dict[str, Path]
    metrics: list[dict[str, object]]
    num_events: int
    seconds: float


def synthetic_inputs(seed: int = 0) -> DemoInputs:
    """A short photo-textured sequence of the ``target`` family at 128x160, made on the spot.

    The left exposure (150 ms) is long enough for visible blur; a second frame makes the
    events outlast it. The pair used is the first frame.
    """
    config = SimConfig(
        name="demo",
        family="target",
        rig="cpu",
        sequences=1,
        seed=seed,
        frames=2,
        fps=5.0,
        exposure_ms=150.0,
        lead_ms=100.0,
        preview=False,
    )
    sequence = simulate_sequence(config, 0)
    t_us = int(sequence.frame_t_us[0])
    start, end = int(sequence.exposure_start_us[0]), int(sequence.exposure_end_us[0])
    return DemoInputs(
        left=sequence.left_sharp[0],
        events=sequence.events,
        t_us=t_us,
        left_blurred=sequence.left_blurred[0],
        exposure_us=(start, end),
        left_sharp=sequence.left_sharp[0],
        disparity_left=sequence.disparity_left[0],
        disparity_right=sequence.disparity_right[0],
        right_gray=sequence.right_gray[0],
        source=f"synthetic 'target' scene made on the spot (seed {seed}), 128x160",
    )


def user_inputs(
    left_path: str | Path,
    events_path: str | Path,
    *,
    t_us: int | None = None,
    exposure_us: tuple[int, int] | None = None,
) -> DemoInputs:
    """A user's rectified pair: a left image file and the right camera's event file.

    Args:
        left_path: the intensity image (PNG, JPEG, ...), same size as the event sensor.
        events_path: any readable event file (:func:`evstereo.events.read`).
        t_us: the frame's time on the event clock; default just after the last event.
        exposure_us: the image's exposure; given, the image is also deblurred with EDI.
    """
    image = read_png(left_path)
    left = image.astype(np.float32) / (65535.0 if image.dtype == np.uint16 else 255.0)
    if left.ndim == 2:
        left = np.repeat(left[..., None], 3, axis=2)
    events = read(events_path)
    t = int(t_us) if t_us is not None else int(events.t[-1]) + 1 if len(events) else 0
    return DemoInputs(
        left=left,
        events=events,
        t_us=t,
        left_blurred=left if exposure_us is not None else None,
        exposure_us=exposure_us,
        source=f"{Path(left_path).name} with {Path(events_path).name}",
    )


def _reconstruction(events: Events, t_us: int) -> tuple[np.ndarray, str]:
    """The right view rebuilt from the window's events: the shipped FireNet, or the filter."""
    try:
        recon, name = build("firenet"), "FireNet (shipped weights)"
    except WeightsError:
        recon, name = build("filter"), "high-pass filter (no FireNet weights shipped)"
    window_us = round(WINDOW_MS * 1e3)
    frames = recon.reconstruct(events.window(t_us - window_us, t_us), [t_us])
    return frames[0], name


def run_demo(
    out_dir: str | Path,
    *,
    inputs: DemoInputs | None = None,
    model: str = "default",
    seed: int = 0,
) -> DemoResult:
    """Run the pipeline on ``inputs`` (default: :func:`synthetic_inputs`) into ``out_dir``.

    Writes ``events.h5`` (the right events, DSEC layout), ``events_aligned.h5`` (moved into the
    left view), the PNG panels, ``disparity_left.npy`` and ``report.html``.

    Raises:
        WeightsError: the stereo ``model`` is not shipped and is not a path.
        ShapeError: the image and the event sensor differ in size.
    """
    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    steps = ["scene and events", "reconstruction", "disparity", "alignment", "deblurring", "report"]
    figures: list[Figure] = []
    metrics: list[dict[str, object]] = []
    notes: list[str] = []

    def panel(name: str, title: str, image: np.ndarray, caption: str = "", wide=False) -> None:
        save_png(out / f"{name}.png", image)
        figures.append(Figure(title, f"{name}.png", caption, wide=wide))

    with make_progress() as progress:
        task = progress.add_task("demo", total=len(steps))

        def advance(label: str) -> None:
            progress.update(task, advance=1, description=label)

        progress.update(task, description=steps[0])
        data = inputs if inputs is not None else synthetic_inputs(seed)
        H, W = data.left.shape[:2]
        events_path = out / "events.h5"
        write(data.events, events_path)
        window = data.events.window(data.t_us - round(WINDOW_MS * 1e3), data.t_us)
        panel("left", "left intensity frame", data.left, f"t = {data.t_us} us")
        panel(
            "events",
            "right events",
            render_events(window),
            f"{len(window)} events in the {WINDOW_MS:g} ms before the frame (ON red, OFF blue)",
        )
        panel(
            "voxel",
            "right voxel grid",
            voxel_to_image(to_voxel_grid(window, num_bins=5)),
            "5 time bins, oldest on the left (red positive, blue negative)",
            wide=True,
        )
        advance(steps[1])

        recon_image, recon_name = _reconstruction(data.events, data.t_us)
        panel("reconstruction", "right view from events", recon_image, recon_name)
        if data.right_gray is not None:
            panel("right_gray", "right view, ground truth", data.right_gray)
        advance(steps[2])

        pipeline = StereoPipeline.load(model)
        d_left, d_right = pipeline.predict(
            data.left, data.events, t_end_us=data.t_us, window_ms=WINDOW_MS
        )
        np.save(out / "disparity_left.npy", d_left)
        truth = data.disparity_left
        max_disp = float(np.nanmax(truth if truth is not None else d_left)) or 1.0
        panel(
            "disparity",
            "predicted disparity (left view)",
            colorize_disparity(d_left, max_disp=max_disp),
            f"{pipeline.describe()}; colours 0 to {max_disp:.1f} px (magma)",
        )
        if data.disparity_left is not None:
            panel(
                "disparity_gt",
                "ground-truth disparity",
                colorize_disparity(data.disparity_left, max_disp=max_disp),
                "same colours",
            )
            scores = stereo_metrics(d_left, data.disparity_left)
            metrics.append(
                {
                    "step": "disparity (left view)",
                    "EPE px": scores["epe"],
                    ">1 px %": 100 * scores["bad1"],
                    ">3 px %": 100 * scores["bad3"],
                    "PSNR dB": "",
                    "SSIM": "",
                }
            )
        advance(steps[3])

        aligned = align_events(data.events, d_right)
        write(aligned, out / "events_aligned.h5")
        aligned_window = aligned.window(data.t_us - round(WINDOW_MS * 1e3), data.t_us)
        panel(
            "events_before",
            "events over the frame, as recorded",
            render_events(window, background=data.left),
        )
        panel(
            "events_after",
            "events over the frame, aligned",
            render_events(aligned_window, background=data.left),
            "moved by the predicted right-view disparity",
        )
        advance(steps[4])

        if data.left_blurred is not None and data.exposure_us is not None:
            t_start, t_end = data.exposure_us
            span = (int(data.events.t[0]), int(data.events.t[-1]))
            sharp_aligned, c_aligned = deblur(
                data.left_blurred, aligned, t_start, t_end, span_us=span
            )
            # events kept only where the two predicted views agree (apps.align): misplaced
            # events draw false edges, missing ones leave blur
            checked = align_events(
                data.events,
                consistent_right_disparity(d_right, d_left, threshold_px=LR_CHECK_PX),
            )
            sharp_checked, c_checked = deblur(
                data.left_blurred, checked, t_start, t_end, span_us=span
            )
            # D^r refined where the exposure's events fall on the blurred frame's edges
            exposure = data.events.window(t_start, t_end)
            refined = align_events(
                data.events, refine_right_disparity(d_right, exposure, data.left_blurred)
            )
            sharp_refined, c_refined = deblur(
                data.left_blurred, refined, t_start, t_end, span_us=span
            )
            panel(
                "blurred", "blurred left frame", data.left_blurred, f"exposure {t_end - t_start} us"
            )
            panel(
                "deblurred",
                "deblurred with aligned events (EDI)",
                sharp_aligned[0],
                f"c = {c_aligned:.3f}",
            )
            panel(
                "deblurred_checked",
                "deblurred, left-right-checked events",
                sharp_checked[0],
                f"c = {c_checked:.3f}; {100 * len(checked) / max(len(aligned), 1):.0f} % of the "
                f"aligned events pass the {LR_CHECK_PX:g} px check",
            )
            panel(
                "deblurred_refined",
                "deblurred, events aligned by the refined disparity",
                sharp_refined[0],
                f"c = {c_refined:.3f}; D^r refined on the exposure's events "
                "(apps.refine_right_disparity)",
            )
            if data.left_sharp is not None:
                sharp_raw, _ = deblur(data.left_blurred, data.events, t_start, t_end, span_us=span)
                for label, image in (
                    ("blurred input", data.left_blurred),
                    ("EDI, unaligned events", sharp_raw[0]),
                    ("EDI, aligned events", sharp_aligned[0]),
                    ("EDI, left-right-checked events", sharp_checked[0]),
                    ("EDI, events aligned by the refined disparity", sharp_refined[0]),
                ):
                    q = image_quality(data.left_sharp, image)
                    metrics.append(
                        {"step": label, "EPE px": "", ">1 px %": "", ">3 px %": "",
                         "PSNR dB": q["psnr"], "SSIM": q["ssim"]}
                    )  # fmt: skip
        else:
            notes.append("No exposure was given, so the frame was not deblurred.")
        advance(steps[5])

        seconds = time.perf_counter() - start
        notes.append(f"Input: {data.source}. Stereo model: {pipeline.describe()}.")
        notes.append(f"Ran in {seconds:.1f} s. Made by `evstereo demo`.")
        report = write_report(out / "report.html", "evstereo demo", figures, metrics, notes)
        progress.update(task, advance=1, description="done")

    return DemoResult(
        out_dir=out,
        report_path=report,
        events_path=events_path,
        images={f.path[:-4]: out / f.path for f in figures},
        metrics=metrics,
        num_events=len(data.events),
        seconds=time.perf_counter() - start,
    )
