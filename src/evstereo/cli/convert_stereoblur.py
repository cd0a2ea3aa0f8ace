"""``evstereo convert-stereoblur SRC --out DST``: Stereo Blur (DAVANet) to evstereo sequences."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app


@app.command("convert-stereoblur")
def convert_stereoblur(
    src: Annotated[Path, typer.Argument(help="The Stereo Blur folder (one folder per sequence).")],
    out: Annotated[Path, typer.Option("--out", help="Output folder (seq_*.h5, index.json).")],
    preset: Annotated[
        str, typer.Option("--preset", help="Event simulator preset: clean, noisy, v2e_default.")
    ] = "clean",
    seed: Annotated[int, typer.Option("--seed", help="Master seed of the event simulation.")] = 0,
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frame rate of the source frames (default 60).")
    ] = None,
    max_motion_px: Annotated[
        float,
        typer.Option(
            "--max-motion-px", help="Insert optical-flow frames where motion exceeds this (px)."
        ),
    ] = 0.5,
    sequence: Annotated[
        list[str] | None,
        typer.Option("--sequence", help="Convert only this sequence (repeatable)."),
    ] = None,
) -> None:
    """Turn the Stereo Blur data set into intensity-event sequences.

    Simulates the right view's events of each sequence and writes the sequences in evstereo's
    synthetic layout (SyntheticStereo reads them).
    """
    import json
    import time

    from evstereo.data.stereoblur import convert_stereoblur as convert
    from evstereo.fileio import check_output_folder

    check_output_folder(out)
    start = time.perf_counter()
    index_path = convert(
        src,
        out,
        preset=preset,
        seed=seed,
        fps=fps,
        max_motion_px=max_motion_px,
        sequences=sequence or None,
    )
    counts = json.loads(index_path.read_text(encoding="utf-8"))["counts"]
    typer.echo(
        f"{counts['sequences']} sequences, {counts['frames']} frames, {counts['events']} events "
        f"written to {out} in {time.perf_counter() - start:.1f} s"
    )
