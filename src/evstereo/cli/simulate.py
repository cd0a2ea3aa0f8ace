"""``evstereo simulate``: generate a synthetic intensity-event stereo data set."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app


@app.command("simulate")
def simulate(
    config: Annotated[
        Path,
        typer.Option("--config", help="A data set config, e.g. configs/sim/synth-pretrain.yaml."),
    ],
    out: Annotated[Path, typer.Option("--out", help="Output folder (seq_XXXXX.h5, index.json).")],
    sequences: Annotated[
        int | None, typer.Option("--sequences", help="Number of sequences (overrides the config).")
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", help="Master seed (overrides the config).")
    ] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", help="Config override key=value (repeatable), e.g. --set frames=4."),
    ] = None,
    workers: Annotated[
        int,
        typer.Option("--workers", help="Processes generating sequences side by side.", min=1),
    ] = 1,
) -> None:
    """Render synthetic stereo sequences (left RGB, right events, exact disparity) to HDF5."""
    import json
    import time

    from evstereo.config import load_config
    from evstereo.fileio import check_output_folder
    from evstereo.sim.dataset import SimConfig, generate_dataset

    check_output_folder(out)
    cfg = load_config(SimConfig, config, overrides or ())
    start = time.perf_counter()
    index_path = generate_dataset(cfg, out, sequences=sequences, seed=seed, workers=workers)
    seconds = time.perf_counter() - start
    counts = json.loads(index_path.read_text(encoding="utf-8"))["counts"]
    typer.echo(
        f"{counts['sequences']} sequences, {counts['frames']} frames, {counts['events']} events "
        f"written to {out} in {seconds:.1f} s"
    )
