"""``evstereo align``: move the event camera's events into the intensity camera's view."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app
from evstereo.errors import ConfigError, ShapeError


def load_frame(path: Path):
    """An image file as float32 ``(H, W)`` gray when its channels are equal, else RGB."""
    import numpy as np

    from evstereo.rig import load_image

    image = load_image(path, gray=False)
    if np.array_equal(image[..., 0], image[..., 1]) and np.array_equal(
        image[..., 0], image[..., 2]
    ):
        return np.ascontiguousarray(image[..., 0])
    return image


def check_frame_size(image, sensor_size: tuple[int, int], name: str) -> None:
    """ShapeError when an image's size is not the events' sensor size."""
    if tuple(image.shape[:2]) != tuple(sensor_size):
        raise ShapeError(
            f"{name} is {image.shape[0]}x{image.shape[1]} but the events are on a "
            f"{sensor_size[0]}x{sensor_size[1]} sensor: rectify both to one grid first "
            "(evstereo rectify)"
        )


def model_disparity(model: str, image, events, t_end_us: int | None, window_ms: float):
    """``(D^l, D^r)`` predicted by a matcher that gives both views: a stereo model
    (:class:`evstereo.pipeline.StereoPipeline`) or ``sgbm`` (:func:`evstereo.eval.build_matcher`;
    SGBM leaves NaN where it finds no match).

    Raises:
        ConfigError: a matcher that predicts the left view only.
        WeightsError: no model of that name or path.
    """
    from evstereo.eval.matcher import build_matcher  # torch: loaded by the commands that need it

    matcher = build_matcher(model)
    predict = getattr(matcher, "predict", None)
    if predict is None:
        raise ConfigError(
            f"--model {model} predicts the left view only; align needs both views' disparities "
            "(give a right-view map with --disparity instead)"
        )
    return predict(image, events, t_end_us=t_end_us, window_ms=window_ms)


@app.command("align")
def align(
    left: Annotated[Path, typer.Option("--left", help="Left (intensity) image, rectified.")],
    events: Annotated[
        Path, typer.Option("--events", help="Right (event camera) events, rectified, any format.")
    ],
    out: Annotated[Path, typer.Option("--out", help="Aligned events to write (DSEC .h5).")],
    disparity: Annotated[
        Path | None,
        typer.Option("--disparity", help="Disparity map: .npy (float, NaN invalid) or 16-bit PNG."),
    ] = None,
    disparity_view: Annotated[
        str, typer.Option("--disparity-view", help="Grid of the disparity: right or left.")
    ] = "right",
    model: Annotated[
        str | None,
        typer.Option(
            "--model",
            help="Predict D^r with this matcher: a shipped model name, a run folder or a "
            ".safetensors file (its voxel window should be --window-ms), any of them with "
            "+guided, or 'sgbm'.",
        ),
    ] = None,
    t_end_us: Annotated[
        int | None, typer.Option("--t-end-us", help="Use only the events of [T - W, T).")
    ] = None,
    window_ms: Annotated[
        float, typer.Option("--window-ms", help="Window W before --t-end-us, milliseconds.")
    ] = 50.0,
    rounding: Annotated[
        str, typer.Option(help="Rounding of aligned columns: nearest, floor or ceil.")
    ] = "nearest",
    lr_check: Annotated[
        float | None,
        typer.Option(
            "--lr-check",
            help="With --model: drop the events where the predicted D^r and D^l disagree by "
            "this many pixels or more (left-right check), instead of moving them to a wrong "
            "place; 1.0 is a good start for deblurring.",
        ),
    ] = None,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            help="push: move each event by D^r; pull: every left pixel takes the events of its "
            "partner x - D^l, none where the right camera does not see it (needs --model or "
            "--disparity-view left; the better input for deblur and interpolate).",
        ),
    ] = "push",
    fatten_px: Annotated[
        int | None,
        typer.Option(
            "--fatten-px",
            help="With --method pull: give each pixel the largest disparity within this many "
            "pixels on its row first, so that the events a moving foreground edge leaves on "
            "the background move with the foreground (default: 2, chosen on validation data "
            "for deblurring; 0 turns it off).",
        ),
    ] = None,
    refine: Annotated[
        bool,
        typer.Option(
            "--refine",
            help="Refine D^r where the events fall on the image's edges "
            "(evstereo.apps.refine_right_disparity) before moving them; the events read "
            "should be the image's exposure (--t-end-us and --window-ms).",
        ),
    ] = False,
) -> None:
    """Move the right events into the intensity camera's view.

    Writes the aligned events (DSEC layout) to OUT and PNG overlays of the events on the image
    before and after alignment (aligned_before.png, aligned_after.png beside OUT).
    """
    from evstereo.apps.align import (
        DEFAULT_FATTEN_PX,
        align_events,
        consistent_right_disparity,
        fatten_foreground,
        gather_events_to_left,
        left_to_right_disparity,
        load_disparity,
        visible_in_right,
    )
    from evstereo.apps.refine import refine_right_disparity
    from evstereo.events.io import read as read_events
    from evstereo.events.io import write as write_events
    from evstereo.fileio import check_output_paths, write_text_atomic
    from evstereo.viz import render_events, save_png

    if method not in ("push", "pull"):
        raise ConfigError(f"--method must be push or pull, got {method!r}")
    if method == "pull" and (refine or (model is None and disparity_view != "left")):
        raise ConfigError(
            "--method pull needs a left-view disparity (--model, or --disparity with "
            "--disparity-view left) and does not take --refine"
        )
    if fatten_px is not None and (method != "pull" or fatten_px < 0):
        raise ConfigError(
            f"--fatten-px applies to --method pull and must be >= 0, got {fatten_px} with "
            f"--method {method}"
        )
    fatten = DEFAULT_FATTEN_PX if fatten_px is None else fatten_px
    if disparity_view not in ("right", "left"):
        raise ConfigError(f"--disparity-view must be right or left, got {disparity_view!r}")
    if (disparity is None) == (model is None):
        raise ConfigError("give exactly one of --disparity FILE and --model NAME")
    if window_ms <= 0:
        raise ConfigError(f"--window-ms must be > 0, got {window_ms}")
    if lr_check is not None and (model is None or not lr_check > 0):
        raise ConfigError(
            f"--lr-check needs --model (both views' disparities) and a value > 0, got "
            f"{lr_check} with {'--model' if model else '--disparity'}"
        )
    before, after = out.parent / "aligned_before.png", out.parent / "aligned_after.png"
    check_output_paths(out, before, after, out.with_suffix(".json"))
    image = load_frame(left)
    if t_end_us is None:
        raw = read_events(events)
    else:
        raw = read_events(events, t_start_us=t_end_us - round(window_ms * 1e3), t_end_us=t_end_us)
    check_frame_size(image, raw.sensor_size, f"the left image {left}")
    if refine and disparity is not None and disparity_view == "left":
        raise ConfigError(
            "--refine needs a right-view disparity: --model or --disparity-view right"
        )
    if method == "pull":
        if model is not None:
            d_left, d_right = model_disparity(model, image, raw, t_end_us, window_ms)
        else:
            d_left, d_right = load_disparity(disparity), None
            if tuple(d_left.shape) != raw.sensor_size:
                raise ShapeError(
                    f"the disparity {disparity} is {d_left.shape[0]}x{d_left.shape[1]} but the "
                    f"events are on a {raw.height}x{raw.width} sensor"
                )
        d_left = fatten_foreground(d_left, fatten)
        d_right = None if d_right is None else fatten_foreground(d_right, fatten)
        visible = visible_in_right(d_left, d_right, threshold_px=lr_check or 1.0)
        aligned = gather_events_to_left(raw, d_left, visible=visible)
    elif model is not None:
        d_left, d = model_disparity(model, image, raw, t_end_us, window_ms)
        if refine:  # before the check, which then judges the disparities the events will use
            d = refine_right_disparity(d, raw, image)
        if lr_check is not None:
            d = consistent_right_disparity(d, d_left, threshold_px=lr_check)
    else:
        d = load_disparity(disparity)
        if tuple(d.shape) != raw.sensor_size:
            raise ShapeError(
                f"the disparity {disparity} is {d.shape[0]}x{d.shape[1]} but the events are on "
                f"a {raw.height}x{raw.width} sensor"
            )
        if disparity_view == "left":
            d = left_to_right_disparity(d)
        elif refine:
            d = refine_right_disparity(d, raw, image)
    if method == "push":
        aligned = align_events(raw, d, rounding=rounding)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_events(aligned, out, format="dsec")
    save_png(out.parent / "aligned_before.png", render_events(raw, background=image))
    save_png(out.parent / "aligned_after.png", render_events(aligned, background=image))
    if t_end_us is not None:
        window_us = [t_end_us - round(window_ms * 1e3), t_end_us]
    else:
        window_us = [int(raw.t[0]), int(raw.t[-1]) + 1] if len(raw) else [0, 0]
    summary = {
        "window_us": window_us,  # half open [start, end): what evstereo deblur checks
        "events_in": len(raw),
        "events_aligned": len(aligned),
        "model": model,  # the matcher that predicted the disparity (None: --disparity)
        "disparity_view": disparity_view,
        "lr_check_px": lr_check,
        "refined": refine,
        "method": method,
        "fatten_px": fatten if method == "pull" else None,
    }
    write_text_atomic(out.with_suffix(".json"), json.dumps(summary, indent=2) + "\n")
    typer.echo(
        f"aligned {len(aligned)}/{len(raw)} events to the left view; wrote {out}, "
        f"{out.parent / 'aligned_before.png'}, {out.parent / 'aligned_after.png'}"
    )
