"""``evstereo predict``: the left-view disparity of one image and the right sensor's events."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import StereoPrecisionOption, app


def preview_path(out: Path) -> Path:
    """``<out stem>_color.png`` beside ``out``."""
    return out.with_name(f"{out.stem}_color.png")


@app.command("predict")
def predict(
    left: Annotated[Path, typer.Option("--left", help="The left (intensity) image, rectified.")],
    out: Annotated[
        Path, typer.Option("--out", help="OUT.npy (float32, NaN invalid) or OUT.png (16-bit).")
    ],
    events: Annotated[
        Path | None,
        typer.Option("--events", help="The right sensor's events, rectified to the image."),
    ] = None,
    right: Annotated[
        Path | None,
        typer.Option(
            "--right",
            help="Instead of --events: the right intensity image, for an intensity-intensity "
            "model (pretrain-gray).",
        ),
    ] = None,
    model: Annotated[
        str,
        typer.Option(
            "--model",
            help="'default', a shipped model name, a run folder or a path, 'sgbm', "
            "'edge-sgbm' (the classical cross-modal matcher), or a model name with +guided "
            "(guided by SGBM's confident matches, e.g. default+guided).",
        ),
    ] = "default",
    t_end_us: Annotated[
        int | None,
        typer.Option("--t-end-us", help="End of the event window, us (default: the last event)."),
    ] = None,
    window_ms: Annotated[
        float | None,
        typer.Option("--window-ms", help="Window length, ms (default: the model card's)."),
    ] = None,
    assume_image_size: Annotated[
        bool,
        typer.Option(
            "--assume-image-size",
            help="The events file stores no sensor size (.npy, text): take the image's.",
        ),
    ] = False,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
    precision: StereoPrecisionOption = "float32",
) -> None:
    """Predict the left-view disparity; writes OUT and a colour preview <out>_color.png."""
    import numpy as np

    from evstereo.devices import resolve_device
    from evstereo.errors import ConfigError
    from evstereo.eval.matcher import build_matcher
    from evstereo.fileio import atomic_paths, check_output_paths
    from evstereo.model_limits import ModelLimits, saturation_warning
    from evstereo.recording import read_image_pair, read_pair
    from evstereo.viz import colorize_disparity, save_png, write_disparity_png

    suffix = out.suffix.lower()
    if suffix not in (".npy", ".png"):
        raise ConfigError(f"--out must end in .npy or .png, got {out}")
    check_output_paths(out, preview_path(out))
    resolve_device(device)
    if (events is None) == (right is None):
        raise ConfigError("give the right view as one of --events FILE and --right IMAGE")
    if right is not None:
        image, stream = read_image_pair(left, right)
    else:
        image, stream = read_pair(left, events, assume_image_size=assume_image_size)
    matcher = build_matcher(model, device=device, precision=precision)
    card = getattr(matcher, "card", None)
    limits = (
        ModelLimits.from_card(card, matcher.max_disp_px)
        if card is not None
        else ModelLimits(max_disp_px=float(matcher.max_disp_px))
    )
    typer.echo(f"model {model}: {limits.describe()}", err=True)
    d_left = matcher.disparity(image, stream, t_end_us=t_end_us, window_ms=window_ms)
    warning = saturation_warning(d_left, limits.max_disp_px)
    if warning is not None:
        typer.echo(warning, err=True)
    preview = preview_path(out)
    colour = colorize_disparity(d_left, max_disp=float(matcher.max_disp_px))
    with atomic_paths(out, preview) as (out_tmp, preview_tmp):  # both files, or neither
        if suffix == ".npy":
            with open(out_tmp, "wb") as f:
                np.save(f, d_left.astype(np.float32))
        else:
            write_disparity_png(out_tmp, d_left)
        save_png(preview_tmp, colour)
    finite = d_left[np.isfinite(d_left)]
    typer.echo(
        f"disparity {d_left.shape[0]}x{d_left.shape[1]} in [{finite.min():.2f}, "
        f"{finite.max():.2f}] px ({matcher.describe()}) -> {out}, {preview}"
    )
