"""``evstereo info FILE``: format, sensor size, count, duration, rate and polarity of a file;
``evstereo info --model M``: a stereo model's card, with its disparity range and trained size."""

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


def model_summary(model: str) -> dict[str, object]:
    """What ``info --model`` prints: name, source, net, right input, limits, training, metrics.

    Raises:
        WeightsError: no such model.
    """
    from evstereo.model_limits import ModelLimits

    if model == "edge-sgbm":
        from evstereo.eval.edge_sgbm import EdgeSgbm

        matcher = EdgeSgbm()
        limits = ModelLimits(max_disp_px=float(matcher.max_disp_px))
        return {
            "model": model,
            "net": matcher.describe(),
            "max_disp_px": limits.max_disp_px,
            "trained_size": None,
            "limits": limits.describe() + ", not trained (a classical matcher)",
            "params": matcher.params(),
        }
    from evstereo.eval.guided import GuidedMatcher, split_guided
    from evstereo.pipeline import StereoPipeline, resolve_weights

    base = split_guided(model) or model
    pipe = StereoPipeline.load(base)
    card = pipe.card
    limits = ModelLimits.from_card(card, pipe.max_disp_px)
    val = (card.get("metrics") or {}).get("val") or {}
    net = GuidedMatcher(pipe).describe() if base != model else pipe.describe()
    return {
        "model": model,
        "weights": str(resolve_weights(base)),
        "name": card.get("name"),
        "net": net,
        "max_disp_px": limits.max_disp_px,
        "trained_size": None if limits.trained_size is None else list(limits.trained_size),
        "trained_on": limits.trained_on,
        "limits": limits.describe(),
        "mode": card.get("mode"),
        "steps": card.get("steps"),
        "command": card.get("command"),
        "val_epe": val.get("epe"),
        "adapted_from": card.get("adapted_from"),
        "parameters": card.get("parameters"),
    }


@app.command("info")
def info(
    file: Annotated[
        Path | None, typer.Argument(help="An event file in any readable format.")
    ] = None,
    model: Annotated[
        str | None,
        typer.Option(
            "--model",
            help="Describe a stereo model instead (a shipped name, a run folder, edge-sgbm, "
            "or one of them with +guided): its disparity range and trained size.",
        ),
    ] = None,
    format: FormatOpt = None,
    height: HeightOpt = None,
    width: WidthOpt = None,
    option: OptionOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """Print an event file's format, sensor size, event count, duration, rate and polarity
    (or, with --model, a stereo model's limits and card)."""
    from rich.console import Console
    from rich.table import Table

    if (file is None) == (model is None):
        raise ConfigError("give an event FILE or --model M (one of the two)")
    if model is not None:
        summary = model_summary(model)
        if as_json:
            typer.echo(json.dumps(summary, indent=2, default=str))
            return
        table = Table(title=f"model {model}", show_header=False)
        table.add_column("field", style="bold")
        table.add_column("value")
        for key, value in summary.items():
            if value is not None:
                table.add_row(key, json.dumps(value) if isinstance(value, dict) else str(value))
        Console(soft_wrap=True).print(table)
        return
    assert file is not None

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
