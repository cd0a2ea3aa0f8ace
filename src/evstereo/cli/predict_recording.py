"""``evstereo predict-recording``: a disparity map for every frame of a recording."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import StereoPrecisionOption, app


@app.command("predict-recording")
def predict_recording(
    out: Annotated[Path, typer.Option("--out", help="Output folder (must not exist).")],
    left: Annotated[
        Path | None,
        typer.Option("--left", help="Folder of left (intensity) frames, rectified, sorted names."),
    ] = None,
    timestamps: Annotated[
        Path | None,
        typer.Option(
            "--timestamps",
            help="One time per frame, us, one per line (default: timestamps.txt in --left "
            "or its parent).",
        ),
    ] = None,
    events: Annotated[
        Path | None,
        typer.Option("--events", help="The right sensor's events file, rectified to the frames."),
    ] = None,
    dsec: Annotated[
        Path | None,
        typer.Option("--dsec", help="A DSEC sequence folder instead of --left/--events."),
    ] = None,
    size: Annotated[
        str | None,
        typer.Option("--size", help="With --dsec: the rectified size HxW (default 480x640)."),
    ] = None,
    model: Annotated[
        str,
        typer.Option(
            "--model",
            help="'default', a shipped model name, a run folder or a path, any of them with "
            "+guided (guided by SGBM's confident matches).",
        ),
    ] = "default",
    disparity_format: Annotated[
        str, typer.Option("--format", help="png (16-bit, DSEC) or npy (float32, NaN invalid).")
    ] = "png",
    preview: Annotated[
        str, typer.Option("--preview", help="video (mp4; a strip if no codec), strip or none.")
    ] = "video",
    window_ms: Annotated[
        float | None,
        typer.Option("--window-ms", help="Window length, ms (default: the model card's)."),
    ] = None,
    assume_image_size: Annotated[
        bool,
        typer.Option(
            "--assume-image-size",
            help="The events file stores no sensor size (.npy, text): take the frames'.",
        ),
    ] = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an existing output folder.")
    ] = False,
    stream: Annotated[
        bool,
        typer.Option(
            "--stream",
            help="A reconstruction model keeps its reconstructor's state from frame to frame "
            "(one reconstruction a frame instead of one per history window): faster, a little "
            "less accurate (docs/results/streaming.md).",
        ),
    ] = False,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
    precision: StereoPrecisionOption = "float32",
) -> None:
    """Predict the left-view disparity of every frame: OUT/<frame>.png (or .npy),
    OUT/timestamps.txt and a preview (OUT/preview.mp4 or OUT/preview.png)."""
    from evstereo.cli.rectify import parse_size
    from evstereo.errors import ConfigError
    from evstereo.eval.guided import GuidedMatcher, split_guided
    from evstereo.pipeline import StereoPipeline
    from evstereo.recording import DsecRecording, FolderRecording
    from evstereo.recording import predict_recording as run

    if dsec is not None:
        if left is not None or events is not None or timestamps is not None:
            raise ConfigError(
                "--dsec reads the sequence's own frames and events: drop --left, "
                "--events and --timestamps"
            )
        recording = DsecRecording(dsec, size=parse_size(size))
    else:
        if left is None or events is None:
            raise ConfigError(
                "give --left DIR and --events FILE (with --timestamps FILE), or --dsec SEQUENCE"
            )
        if size is not None:
            raise ConfigError("--size applies to --dsec only (rectify a folder's frames first)")
        recording = FolderRecording(left, timestamps, events, assume_image_size=assume_image_size)
    if out.exists() and not overwrite:
        raise ConfigError(f"{out} exists: pass --overwrite or another --out folder")
    guided = split_guided(model)
    pipe = StereoPipeline.load(guided or model, device=device, precision=precision)
    if guided is not None:
        pipe = GuidedMatcher(pipe)
    note = None if stream else reconstruction_cost(pipe)
    if note is not None:
        typer.echo(note, err=True)
    result = run(
        pipe,
        recording,
        out,
        disparity_format=disparity_format,  # type: ignore[arg-type]
        preview=preview,  # type: ignore[arg-type]
        window_ms=window_ms,
        overwrite=overwrite,
        stream=stream,
    )
    empty = (
        f", {len(result.empty)} with no event in their window (all invalid)" if result.empty else ""
    )
    rate = result.frames_per_s
    speed = f", {rate:.1f} frames/s after the first" if rate == rate else ""
    shown = f", preview {result.preview}" if result.preview is not None else ""
    typer.echo(
        f"{len(result.files)} disparity maps ({pipe.describe()}){empty}{speed} -> {out}{shown}"
    )


def reconstruction_cost(pipe) -> str | None:
    """What a model with a reconstruction front end costs per frame (``None`` for a model fed
    the voxel grid or a gray image): its reconstructor runs from its initial state through the
    model's history windows for every frame, as it was trained."""
    if pipe.reconstructor is None:
        return None
    windows = pipe.inputs.recon_history + 1
    return (
        f"note: {pipe.name} reconstructs the right view through {windows} event "
        f"window{'s' if windows > 1 else ''} for every frame, as it was trained; --stream "
        "keeps its state from frame to frame instead (one window a frame), and a model fed "
        "the voxel grid (--model voxel) runs without a reconstructor"
    )
