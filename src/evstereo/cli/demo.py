"""``evstereo demo``: run the main job on data made on the spot."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app


@app.command("demo")
def demo(
    out: Annotated[Path, typer.Option("--out", help="Folder for the outputs.")] = Path(
        "evstereo-demo"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the synthetic recording.")] = 0,
) -> None:
    """Simulate a short recording, write its events, and save voxel-grid and event images."""
    from evstereo.demo import run_demo

    result = run_demo(out, seed=seed)
    typer.echo(
        f"{result.num_events} events over {result.duration_us / 1000:.1f} ms written to "
        f"{result.events_path}"
    )
    typer.echo(f"images in {result.out_dir}: " + ", ".join(p.name for p in result.images.values()))
