"""``evstereo landscape``: each matching loss over shifts around a reference alignment (the
paper's Figure 3) for one image and the right sensor's events."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app, command_line


def _names(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


@app.command("landscape")
def landscape(
    left: Annotated[Path, typer.Option("--left", help="The left (intensity) image, rectified.")],
    events: Annotated[
        Path, typer.Option("--events", help="The right sensor's events, rectified to the image.")
    ],
    out: Annotated[
        Path, typer.Option("--out", help="Folder for landscape.json, curves.png, heatmaps.png.")
    ],
    model: Annotated[
        str | None,
        typer.Option(
            "--model",
            help="A model ('default', a shipped name, a run folder): its prediction is the "
            "reference when no --disparity is given, and its own right input is studied.",
        ),
    ] = None,
    disparity: Annotated[
        Path | None,
        typer.Option(
            "--disparity",
            help="Ground-truth left disparity (.npy, NaN invalid, or 16-bit .png): the reference.",
        ),
    ] = None,
    disparity_right: Annotated[
        Path | None,
        typer.Option(
            "--disparity-right", help="Ground-truth right disparity, for the occlusion mask."
        ),
    ] = None,
    inputs: Annotated[
        str,
        typer.Option(
            "--inputs",
            help="Comma-separated right inputs: firenet, e2vid, filter, voxel, count, and "
            "'model' (the model's own; added first when --model is given).",
        ),
    ] = "firenet,e2vid,voxel,count",
    losses: Annotated[
        str,
        typer.Option(
            "--losses",
            help="Comma-separated losses: l1, l1_grad, ssim, ssim_grad, ssim_grad_ms, census, "
            "zncc (default all).",
        ),
    ] = "",
    max_shift_px: Annotated[
        float, typer.Option("--max-shift-px", help="Horizontal shifts up to +-this, px.")
    ] = 5.0,
    step_px: Annotated[float, typer.Option("--step-px", help="Step of the curves, px.")] = 0.25,
    max_shift_y_px: Annotated[
        float, typer.Option("--max-shift-y-px", help="Vertical shifts of the heat maps, px.")
    ] = 2.0,
    t_end_us: Annotated[
        int | None,
        typer.Option("--t-end-us", help="End of the event window, us (default: the last event)."),
    ] = None,
    window_ms: Annotated[
        float | None,
        typer.Option("--window-ms", help="Window length, ms (default: the model card's, or 50)."),
    ] = None,
    recon_history: Annotated[
        int, typer.Option("--recon-history", help="Earlier windows before a reconstruction.")
    ] = 5,
    assume_image_size: Annotated[
        bool,
        typer.Option(
            "--assume-image-size",
            help="The events file stores no sensor size (.npy, text): take the image's.",
        ),
    ] = False,
    device: Annotated[
        str, typer.Option("--device", help="cpu or cuda: where the nets run.")
    ] = "cpu",
) -> None:
    """Draw and measure each loss over shifts of the right view around a reference disparity."""
    from evstereo.apps.align import load_disparity
    from evstereo.errors import ConfigError, FormatError
    from evstereo.eval.landscape import ShiftGrid, rows_to_compute
    from evstereo.eval.landscape_inputs import study_recording
    from evstereo.eval.landscape_plots import write_study
    from evstereo.progress import make_progress
    from evstereo.recording import read_pair

    if model is None and disparity is None:
        raise ConfigError(
            "give --disparity (ground truth) or --model (its prediction) as the reference"
        )
    if disparity is None and disparity_right is not None:
        raise ConfigError("--disparity-right needs --disparity")
    if not left.is_file():
        raise FormatError(f"no left image at {left}")
    if not events.is_file():
        raise FormatError(f"no events file at {events}")
    names = _names(inputs)
    pipe = None
    if model is not None:
        from evstereo.pipeline import StereoPipeline

        pipe = StereoPipeline.load(model, device=device)
        names = ["model", *[n for n in names if n != "model"]]
    if not names:
        raise ConfigError("--inputs names no right input")
    image, stream = read_pair(left, events, assume_image_size=assume_image_size)
    d_left = load_disparity(disparity) if disparity is not None else None
    d_right = load_disparity(disparity_right) if disparity_right is not None else None
    grid = ShiftGrid(
        max_x_px=max_shift_px,
        step_x_px=step_px,
        max_y_px=max_shift_y_px,
        heat_step_x_px=step_px * max(1, round(1.0 / step_px)),  # about 1 px
    )
    with make_progress() as progress:
        task = progress.add_task("landscapes", total=len(names) * rows_to_compute(grid))
        landscapes, reference = study_recording(
            image,
            stream,
            disparity_left=d_left,
            disparity_right=d_right,
            pipeline=pipe,
            names=names,
            t_end_us=t_end_us,
            window_ms=window_ms,
            history=recon_history,
            grid=grid,
            losses=_names(losses) or None,
            progress=lambda: progress.advance(task),
            device=device,
        )
    meta = {
        "command": command_line(),
        "left": str(left),
        "events": str(events),
        "reference": reference,
    }
    paths = write_study(out, landscapes, meta, title=f"{left.name}: {reference['kind']}")
    typer.echo(
        f"{len(landscapes)} right inputs x {len(next(iter(landscapes.values())))} losses "
        f"-> {paths['json']}, {paths['curves']}, {paths['heatmaps']}"
    )
