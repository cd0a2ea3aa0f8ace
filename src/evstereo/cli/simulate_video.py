"""``evstereo simulate-video SOURCE --out events.h5``: events from a user's frames or video."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app


@app.command("simulate-video")
def simulate_video(
    source: Annotated[
        Path, typer.Argument(help="A folder of images (optional timestamps.txt) or a video file.")
    ],
    out: Annotated[
        Path, typer.Option("--out", help="Output event file (.h5: DSEC layout; .txt, .npz).")
    ],
    preset: Annotated[
        str, typer.Option("--preset", help="Simulator preset: clean, noisy or v2e_default.")
    ] = "clean",
    seed: Annotated[int, typer.Option("--seed", help="Seed of thresholds and noise.")] = 0,
    fps: Annotated[
        float | None,
        typer.Option("--fps", help="Frame rate (needed for a folder without timestamps.txt)."),
    ] = None,
    max_motion_px: Annotated[
        float,
        typer.Option(
            "--max-motion-px",
            help="Insert optical-flow frames where motion exceeds this (px); 0 disables.",
        ),
    ] = 0.5,
    threads: Annotated[
        int | None,
        typer.Option("--threads", help="Simulator threads (default: every usable core).", min=1),
    ] = None,
) -> None:
    """Simulate an event camera watching the frames of SOURCE and write the events."""
    import time

    from evstereo.events.io import output_format, write
    from evstereo.fileio import check_output_path
    from evstereo.sim.video import events_from_video

    output_format(check_output_path(out))
    start = time.perf_counter()
    events = events_from_video(
        source,
        preset,
        max_motion_px if max_motion_px > 0 else math.inf,
        fps=fps,
        seed=seed,
        threads=threads,
    )
    name = write(events, out)
    typer.echo(
        f"{len(events)} events ({events.height}x{events.width}, {events.describe_span()}) "
        f"written to {out} ({name}) in {time.perf_counter() - start:.1f} s"
    )
