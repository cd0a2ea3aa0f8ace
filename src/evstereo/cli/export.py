"""``evstereo export``: ship a run's weights with a card naming the split that chose it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app, command_line


@app.command("export")
def export(
    run: Annotated[Path, typer.Argument(help="A finished run folder (model.safetensors).")],
    name: Annotated[
        str, typer.Option("--as", help="Shipped name: writes stereo-<NAME>.safetensors + .json.")
    ],
    val: Annotated[
        Path,
        typer.Option("--val", help="The validation set that chose this run (evstereo simulate)."),
    ] = Path("data/synth-target-val"),
    test: Annotated[
        Path, typer.Option("--test", help="The test set, read once for the card's figures.")
    ] = Path("data/synth-target-test"),
    dest: Annotated[
        Path | None,
        typer.Option("--dest", help="Weights folder (default: src/evstereo/weights, shipped)."),
    ] = None,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
) -> None:
    """Export a self-supervised run as a shipped model.

    Choose the run on validation figures (docs/results/table1.md proposes one per shipped
    name); this command evaluates it on --val (recorded as the card's `selection`) and on
    --test once (the card's `metrics.benchmark`), then writes the weights and card into --dest.
    """
    from evstereo.eval.ship import ship_run

    if dest is None:
        dest = Path(__file__).resolve().parents[1] / "weights"
    target = ship_run(
        run,
        f"stereo-{name}",
        dest=dest,
        val_dir=val,
        test_dir=test,
        command=command_line(),
        device=device,
    )
    typer.echo(f"shipped {run} as {target}")
