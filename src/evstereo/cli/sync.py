"""``evstereo sync``: the offset between the event camera's and the frame camera's clocks."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app


@app.command("sync")
def sync(
    events: Annotated[
        Path, typer.Option("--events", help="Event file of the event camera (its clock).")
    ],
    frames: Annotated[
        Path,
        typer.Option(
            "--frames",
            help="Folder of frames with timestamps.txt, or a timestamps file (frame clock, µs).",
        ),
    ],
    triggers: Annotated[
        Path | None,
        typer.Option(
            "--triggers",
            help="Trigger times recorded by the event camera (text, one per line, µs).",
        ),
    ] = None,
    max_offset_us: Annotated[
        float | None,
        typer.Option("--max-offset-us", help="Only consider offsets up to this magnitude."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Estimate the clock offset between the event camera and the frame camera.

    offset_us satisfies t_frame = t_event + offset_us; from triggers if given, otherwise by
    correlating the event rate with the frames' log-difference energy.
    """
    from evstereo.errors import FormatError
    from evstereo.events.io import read as read_events
    from evstereo.rig import estimate_offset, read_frames, read_timestamps

    stream = read_events(events)
    frame_set = read_frames(frames)
    trigger_t = read_timestamps(triggers) if triggers is not None else None
    if trigger_t is None and frame_set.images is None:
        raise FormatError(
            f"{frames} holds timestamps only: give --triggers, or a folder of frames with images "
            "for the activity method"
        )
    result = estimate_offset(
        stream, frame_set, triggers_us=trigger_t, max_abs_offset_us=max_offset_us
    )
    if as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    typer.echo(
        f"offset_us {result.offset_us:.1f}  (t_frame = t_event + offset; method {result.method}, "
        f"confidence {result.confidence:.3f}, ambiguity {result.ambiguity:.3f}, matched {result.matched})"
    )
