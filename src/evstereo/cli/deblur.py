"""``evstereo deblur`` (EDI) and ``evstereo interpolate``: sharp frames from a blurred frame, or
in-between frames from two frames, with events aligned to the intensity camera."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.align import check_frame_size, load_frame
from evstereo.cli.app import app
from evstereo.errors import ConfigError


def recorded_span(path: Path) -> tuple[int, int] | None:
    """The half-open window ``[t_start, t_end)`` that ``evstereo align`` recorded for the
    events file ``path`` (in ``<path stem>.json`` beside it), or None."""
    sidecar = path.with_suffix(".json")
    if not sidecar.is_file():
        return None
    try:
        summary = json.loads(sidecar.read_text())
        return int(summary["window_us"][0]), int(summary["window_us"][1])
    except (ValueError, KeyError, TypeError, IndexError):
        return None


def read_events_covering(path: Path, t_start_us: int, t_end_us: int):
    """The events of ``[t_start, t_end)`` of a file and the half-open span ``[lo, hi)`` it was
    recorded over: the window ``evstereo align`` wrote beside it, else first event to last
    event + 1."""
    from evstereo.events.io import detect_format
    from evstereo.events.io import read as read_events

    span = recorded_span(path)
    if detect_format(path) == "dsec":
        from evstereo.events.io.dsec import DsecEventsFile

        with DsecEventsFile(path) as f:
            if span is None:
                span = (f.t_start_us, f.t_end_us + 1) if len(f) else (0, 0)
            return f.read(t_start_us, t_end_us), span
    events = read_events(path)
    if span is None:
        span = (int(events.t[0]), int(events.t[-1]) + 1) if len(events) else (0, 0)
    return events.window(t_start_us, t_end_us), span


def write_frames(out: Path, frames, times, summary: dict) -> None:
    """``frame_000.png``... and ``<command>.json`` into ``out``."""
    from evstereo.fileio import write_text_atomic
    from evstereo.viz import save_png

    out.mkdir(parents=True, exist_ok=True)
    names = []
    for k, frame in enumerate(frames):
        name = f"frame_{k:03d}.png"
        save_png(out / name, frame)
        names.append(name)
    summary = {**summary, "frames": names, "times_us": [int(t) for t in times]}
    write_text_atomic(out / f"{summary['command']}.json", json.dumps(summary, indent=2) + "\n")


@app.command("deblur")
def deblur(
    image: Annotated[Path, typer.Option("--image", help="The blurred intensity image.")],
    events: Annotated[
        Path, typer.Option("--events", help="Events aligned to the image (evstereo align).")
    ],
    t_start_us: Annotated[
        int, typer.Option("--t-start-us", help="Exposure start, us (inclusive).")
    ],
    t_end_us: Annotated[int, typer.Option("--t-end-us", help="Exposure end, us (exclusive).")],
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    c: Annotated[
        float | None, typer.Option("--c", help="Contrast per event (default: searched).")
    ] = None,
    frames: Annotated[int, typer.Option("--frames", help="Sharp frames over the exposure.")] = 1,
    gamma: Annotated[float, typer.Option(help="The camera's response exponent (1: linear).")] = 2.2,
    energy: Annotated[str, typer.Option(help="Contrast search energy: tv, edge, tv+edge.")] = (
        "tv+edge"
    ),
    max_log_correction: Annotated[
        float | None,
        typer.Option(
            "--max-log-correction",
            help="Bound on each pixel's correction |log(L/B)| (0.6 limits the harm of events "
            "a wrong disparity misplaced); default unbounded.",
        ),
    ] = None,
    response: Annotated[
        str,
        typer.Option(
            "--response",
            help="The event sensor's response: log (the EDI paper's) or lin-log (linear below "
            "--knee, as the simulator and v2e).",
        ),
    ] = "log",
    knee: Annotated[
        float, typer.Option("--knee", help="lin-log: the knee intensity in (1/255, 1].")
    ] = 20.0 / 255.0,
    sensor_gain: Annotated[
        float,
        typer.Option(
            "--sensor-gain",
            help="lin-log: the event sensor's intensity per unit of the image's linear "
            "luminance (the cameras' gain ratio).",
        ),
    ] = 1.0,
) -> None:
    """Deblur an image with the events of its exposure (EDI).

    Writes frame_000.png... and deblur.json (c, frame times) into OUT.
    """
    from evstereo.apps.edi import deblur as edi_deblur
    from evstereo.apps.edi import frame_times
    from evstereo.fileio import check_output_folder

    if frames < 1:
        raise ConfigError(f"--frames must be >= 1, got {frames}")
    if response not in ("log", "lin-log"):
        raise ConfigError(f"--response must be log or lin-log, got {response!r}")
    curve = None
    if response == "lin-log":
        from evstereo.apps.edi_response import LinLogResponse

        try:
            curve = LinLogResponse(knee=knee, gain=sensor_gain)
        except ValueError as exc:
            raise ConfigError(f"--knee / --sensor-gain: {exc}") from exc
    check_output_folder(out)
    blurred = load_frame(image)
    window, span = read_events_covering(events, t_start_us, t_end_us)
    check_frame_size(blurred, window.sensor_size, f"the image {image}")
    sharp, c_used = edi_deblur(
        blurred,
        window,
        t_start_us,
        t_end_us,
        c=c,
        num_frames=frames,
        gamma=gamma,
        energy=energy,
        span_us=span,
        max_log_correction=max_log_correction,
        response=curve,
    )
    times = frame_times(t_start_us, t_end_us, frames)
    write_frames(
        out,
        sharp,
        times,
        {"command": "deblur", "c": c_used, "searched": c is None, "energy": energy,
         "gamma": gamma, "t_start_us": t_start_us, "t_end_us": t_end_us,
         "max_log_correction": max_log_correction, "response": response,
         "knee": knee if curve else None, "sensor_gain": sensor_gain if curve else None},
    )  # fmt: skip
    typer.echo(
        f"deblurred with c = {c_used:.4f} ({len(window)} events); wrote {frames} frames to {out}"
    )


@app.command("interpolate")
def interpolate(
    frame0: Annotated[Path, typer.Option("--frame0", help="The first sharp frame.")],
    frame1: Annotated[Path, typer.Option("--frame1", help="The second sharp frame.")],
    t0_us: Annotated[int, typer.Option("--t0-us", help="Time of frame0, us.")],
    t1_us: Annotated[int, typer.Option("--t1-us", help="Time of frame1, us.")],
    events: Annotated[
        Path, typer.Option("--events", help="Events aligned to the frames (evstereo align).")
    ],
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    num: Annotated[int, typer.Option("--num", help="Frames strictly between t0 and t1.")] = 3,
    c: Annotated[
        float | None, typer.Option("--c", help="Contrast per event (default: fitted).")
    ] = None,
    gamma: Annotated[float, typer.Option(help="The camera's response exponent (1: linear).")] = 2.2,
) -> None:
    """Interpolate frames between two frames with the events between them.

    Writes NUM frames at t0 + k (t1 - t0) / (NUM + 1), k = 1..NUM (frame_000.png...) and
    interpolate.json into OUT.
    """
    import numpy as np

    from evstereo.apps.interpolate import interpolate as ev_interpolate
    from evstereo.fileio import check_output_folder

    if num < 1:
        raise ConfigError(f"--num must be >= 1, got {num}")
    check_output_folder(out)
    f0, f1 = load_frame(frame0), load_frame(frame1)
    # the frame at t1 includes the events at t1 (right-continuous, as in EDI)
    window, span = read_events_covering(events, t0_us, t1_us + 1)
    check_frame_size(f0, window.sensor_size, f"frame0 {frame0}")
    check_frame_size(f1, window.sensor_size, f"frame1 {frame1}")
    times = np.rint(t0_us + np.arange(1, num + 1) * (t1_us - t0_us) / (num + 1)).astype(np.int64)
    result, c_used = ev_interpolate(
        f0, f1, t0_us, t1_us, window, times, c=c, gamma=gamma, span_us=span
    )
    write_frames(
        out,
        result,
        times,
        {"command": "interpolate", "c": c_used, "fitted": c is None, "gamma": gamma,
         "t0_us": t0_us, "t1_us": t1_us},
    )  # fmt: skip
    typer.echo(f"interpolated {num} frames with c = {c_used:.4f}; wrote {out}")
