"""``evstereo convert IN OUT``: rewrite an event file in another format (atomically)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app
from evstereo.cli.info import HeightOpt, OptionOpt, WidthOpt, parse_options


@app.command("convert")
def convert(
    source: Annotated[Path, typer.Argument(help="Input event file, any readable format.")],
    target: Annotated[Path, typer.Argument(help="Output file.")],
    format: Annotated[
        str | None,
        typer.Option(
            "--format",
            "-f",
            help="Output format: dsec, event_utils, text, npz or npy (default: from the "
            "output's extension, else dsec).",
        ),
    ] = None,
    in_format: Annotated[
        str | None, typer.Option("--in-format", help="Input format (default: detected).")
    ] = None,
    t_start_us: Annotated[
        int | None, typer.Option("--t-start-us", help="Keep events with t >= this (us).")
    ] = None,
    t_end_us: Annotated[
        int | None, typer.Option("--t-end-us", help="Keep events with t < this (us).")
    ] = None,
    height: HeightOpt = None,
    width: WidthOpt = None,
    option: OptionOpt = None,
) -> None:
    """Convert an event file, optionally a time window of it; the DSEC layout by default."""
    from evstereo.events.io import convert as convert_file

    name, events = convert_file(
        source,
        target,
        format=format,
        in_format=in_format,
        t_start_us=t_start_us,
        t_end_us=t_end_us,
        height=height,
        width=width,
        **parse_options(option),
    )
    typer.echo(f"wrote {len(events)} events ({events.height}x{events.width}) as {name} to {target}")
