"""``evstereo info FILE``: format, sensor size, count, duration, rate and polarity of a file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app
from evstereo.errors import ConfigError


def parse_options(options: list[str] | None) -> dict[str, str]:
    """``["key=value", ...]`` -> ``{"key": "value"}`` for a reader's format options."""
    parsed: dict[str, str] = {}
    for item in options or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--option expects KEY=VALUE (e.g. camera=right), got {item!r}")
        parsed[key.strip()] = value.strip()
    return parsed


FormatOpt = Annotated[
    str | None, typer.Option("--format", "-f", help="Input format (default: detected).")
]
HeightOpt = Annotated[int | None, typer.Option(help="Sensor height, overriding the file's.")]
WidthOpt = Annotated[int | None, typer.Option(help="Sensor width, overriding the file's.")]
OptionOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--option",
        "-o",
        help="Reader option KEY=VALUE, repeatable (camera=right for MVSEC, decoder=... for "
        "AEDAT4/EVT).",
    ),
]


@app.command("info")
def info(
    file: Annotated[Path, typer.Argument(help="An event file in any readable format.")],
    format: FormatOpt = None,
    height: HeightOpt = None,
    width: WidthOpt = None,
    option: OptionOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """Print an event file's format, sensor size, event count, duration, rate and polarity."""
    from rich.console import Console
    from rich.table import Table

    from evstereo.events.io import detect_format, read
    from evstereo.events.stats import describe

    name = format or detect_format(file)
    events = read(file, format=name, height=height, width=width, **parse_options(option))
    stats = describe(events)
    if as_json:
        typer.echo(json.dumps({"file": str(file), "format": name, **stats.to_dict()}, indent=2))
        return
    table = Table(title=str(file), show_header=False)
    table.add_column("field", style="bold")
    table.add_column("value")
    rows = [
        ("format", name),
        ("sensor (H x W)", f"{stats.height} x {stats.width}"),
        ("events", f"{stats.count:,}"),
        ("start / end (us)", f"{stats.t_start_us} / {stats.t_end_us}"),
        ("duration", f"{stats.duration_s:.6f} s"),
        (
            "event rate",
            "n/a" if stats.rate_ev_per_s is None else f"{stats.rate_ev_per_s / 1e6:.3f} Mev/s",
        ),
        (
            "ON fraction",
            "n/a" if stats.on_fraction is None else f"{stats.on_fraction:.4f}",
        ),
    ]
    for field, value in rows:
        table.add_row(field, value)
    Console(soft_wrap=True).print(table)
