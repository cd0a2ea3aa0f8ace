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
    gather_events_to_left,
    gather_events_to_left_fattened,
    refine_right_disparity,
    visible_in_right,
)
from evstereo.apps.edi_response import LinLogResponse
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
"""The left-right check (pixels) of the events used for deblurring."""
DEBLUR_VARIANT = "predicted_refined_push_lr_checked"
"""How the demo aligns the events it deblurs with: the model's ``D^r`` refined on the
exposure's events, left-right-checked, each event pushed (``evstereo align --refine --lr-check
1.0``). Chosen on the blur-heavy *validation* set (``docs/results/alignment_val.md``, the
``sensor`` rows: the variant that does the least harm with the shipped model), not on the test
tables."""
SIMULATED_THRESHOLD = 0.2
"""The contrast threshold of the simulator's ``clean`` preset (the synthetic scene's sensor)."""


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
        contrast: the event sensor's contrast threshold when known (calibrated), used by EDI;
            None searches it per frame.
        response: the event sensor's lin-log response and the cameras' gain ratio when known
            (:class:`evstereo.apps.edi_response.LinLogResponse`); None: EDI's pure log.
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
    contrast: float | None = None
    response: LinLogResponse | None = None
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
    """A short photo-textured sequence of the ``target`` family at 128x160, made on the spot,
    blur-heavy as ``configs/sim/synth-blur-test.yaml``: a 300 ms left exposure over which the
    image moves 8-20 px, events from 300 ms before it. The pair used is the first frame.
    """
    config = SimConfig(
        name="demo",
        family="target",
        rig="cpu",
        sequences=1,
        seed=seed,
        frames=2,
        fps=3.0,
        exposure_ms=300.0,
        lead_ms=300.0,
        preview=False,
    )
    sequence = simulate_sequence(config, 0)
    t_us = int(sequence.frame_t_us[0])
    start, end = int(sequence.exposure_start_us[0]), int(sequence.exposure_end_us[0])
    return DemoInputs(
        left=sequence.left_blurred[0],
        events=sequence.events,
        t_us=t_us,
        left_blurred=sequence.left_blurred[0],
        exposure_us=(start, end),
        left_sharp=sequence.left_sharp[0],
        disparity_left=sequence.disparity_left[0],
        disparity_right=sequence.disparity_right[0],
        right_gray=sequence.right_gray[0],
        contrast=SIMULATED_THRESHOLD,
        response=LinLogResponse(gain=config.right_gain / config.left_gain),
        source=(
            f"synthetic 'target' scene made on the spot (seed {seed}), 128x160, "
            f"{(end - start) / 1e3:g} ms exposure, up to {sequence.max_speed_px_s * (end - start) * 1e-6:.0f} px "
            "of motion during it"
        ),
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
                    "PSNR Y dB": "",
                    "SSIM": "",
                }
            )
        advance(steps[3])

        # every left pixel takes its partner's events, none where the right camera does not
        # see it (apps.align): the alignment that lets EDI sharpen (docs/applications.md)
        visible = visible_in_right(d_left, d_right, threshold_px=LR_CHECK_PX)
        aligned = gather_events_to_left(data.events, d_left, visible=visible)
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
            f"pulled by the predicted left-view disparity; {100 * visible.mean():.0f} % of the "
            f"left pixels pass the {LR_CHECK_PX:g} px left-right check",
        )
        advance(steps[4])

        if data.left_blurred is not None and data.exposure_us is not None:
            t_start, t_end = data.exposure_us
            span = (int(data.events.t[0]), int(data.events.t[-1]) + 1)
            c = data.contrast
            c_note = "the sensor's threshold" if c is not None else "searched"

            def edi(events: Events, weights=None) -> tuple[np.ndarray, float]:
                frames, c_used = deblur(
                    data.left_blurred,
                    events,
                    t_start,
                    t_end,
                    c=c,
                    span_us=span,
                    weights=weights,
                    response=data.response,
                )
                return frames[0], c_used

            # the variant chosen on the validation set (DEBLUR_VARIANT)
            refined = refine_right_disparity(
                d_right, data.events.window(t_start, t_end), data.left_blurred
            )
            checked = consistent_right_disparity(refined, d_left, threshold_px=LR_CHECK_PX)
            sharp_aligned, c_aligned = edi(align_events(data.events, checked))
            quality = {}
            if data.left_sharp is not None:
                quality = {
                    "blurred": image_quality(data.left_sharp, data.left_blurred),
                    "aligned": image_quality(data.left_sharp, sharp_aligned),
                }

            def psnr_note(q: dict) -> str:
                return f"; PSNR {q['psnr']:.2f} dB, luminance {q['psnr_y']:.2f} dB"

            panel(
                "blurred",
                "blurred left frame",
                data.left_blurred,
                f"exposure {t_end - t_start} us"
                + (psnr_note(quality["blurred"]) if quality else ""),
            )
            panel(
                "deblurred",
                "deblurred with events aligned by the model (EDI)",
                sharp_aligned,
                f"c = {c_aligned:.3f} ({c_note}); D^r refined on the events, left-right-checked"
                + (psnr_note(quality["aligned"]) if quality else ""),
            )
            if data.left_sharp is not None:
                panel("sharp", "sharp left frame, ground truth", data.left_sharp)
                rows = [
                    ("blurred input", data.left_blurred),
                    ("EDI, unaligned events", edi(data.events)[0]),
                    (
                        "EDI, events moved by the predicted D^r",
                        edi(align_events(data.events, d_right))[0],
                    ),
                    ("EDI, aligned events", sharp_aligned),
                ]
                gains = {}
                if data.disparity_left is not None:
                    sharp_true = edi(*gather_events_to_left_fattened(
                        data.events, data.disparity_left, data.disparity_right
                    ))[0]  # fmt: skip
                    rows.append(("EDI, events aligned by the true disparity", sharp_true))
                    q_true = image_quality(data.left_sharp, sharp_true)
                    gains["true"] = q_true
                    panel(
                        "deblurred_true",
                        "deblurred, events aligned by the true disparity",
                        sharp_true,
                        "what EDI reaches when the alignment is right" + psnr_note(q_true),
                    )
                for label, image in rows:
                    q = image_quality(data.left_sharp, image)
                    metrics.append(
                        {"step": label, "EPE px": "", ">1 px %": "", ">3 px %": "",
                         "PSNR dB": q["psnr"], "PSNR Y dB": q["psnr_y"], "SSIM": q["ssim"]}
                    )  # fmt: skip
                blurred_q = quality["blurred"]
                for name, q in (("the model's disparity", quality["aligned"]),
                                *((("the true disparity", gains["true"]),) if gains else ())):  # fmt: skip
                    notes.append(
                        f"Deblurring with the events aligned by {name} changes PSNR by "
                        f"{q['psnr'] - blurred_q['psnr']:+.2f} dB (luminance "
                        f"{q['psnr_y'] - blurred_q['psnr_y']:+.2f} dB) against the blurred "
                        "frame (the floor)."
                    )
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
