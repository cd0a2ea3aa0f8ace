"""``evstereo adapt``: fine-tune a model on a user's unlabeled left frames and right events."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app, command_line

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


def left_images(left: Path) -> list[Path]:
    """``left`` itself, or the images in the folder ``left`` sorted by name.

    Raises:
        FormatError: no such file, or a folder without images.
    """
    from evstereo.errors import FormatError

    if left.is_file():
        return [left]
    if left.is_dir():
        found = sorted(p for p in left.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if found:
            return found
        raise FormatError(f"the folder {left} holds no image ({', '.join(IMAGE_SUFFIXES)})")
    raise FormatError(f"no left image or folder at {left}")


def parse_crop(text: str | None) -> tuple[int, int] | None:
    """``"96x128"`` -> ``(96, 128)`` (height x width)."""
    from evstereo.errors import ConfigError

    if text is None:
        return None
    h, sep, w = text.lower().partition("x")
    if not sep or not h.strip().isdigit() or not w.strip().isdigit():
        raise ConfigError(f"--crop expects HEIGHTxWIDTH (e.g. 96x128), got {text!r}")
    return int(h), int(w)


def parse_agreement(text: str, option: str = "--proxy-agreement-px") -> float | None:
    """``"off"`` -> None, ``"1.5"`` -> 1.5 (pixels, >= 0); ``option`` names the flag in
    the error."""
    from evstereo.errors import ConfigError

    if text.strip().lower() == "off":
        return None
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value >= 0:
        raise ConfigError(f"{option} expects pixels >= 0 or off, got {text!r}")
    return value


@app.command("adapt")
def adapt_command(
    left: Annotated[
        Path,
        typer.Option("--left", help="The left image, or a folder of left images (name order)."),
    ],
    events: Annotated[
        Path, typer.Option("--events", help="The right sensor's events, rectified to the image.")
    ],
    out: Annotated[Path, typer.Option("--out", help="The run folder to write.")],
    model: Annotated[
        str, typer.Option("--model", help="A shipped model name or a run folder to start from.")
    ] = "default",
    t_end_us: Annotated[
        list[int] | None,
        typer.Option(
            "--t-end-us",
            help="The instant of each left image, us (repeat once per image, in name order; "
            "default for one image: just after the last event).",
        ),
    ] = None,
    minutes: Annotated[
        float, typer.Option("--minutes", help="Time budget; stops before a step would pass it.")
    ] = 10.0,
    steps: Annotated[int, typer.Option("--steps", help="The most optimizer steps.")] = 400,
    lr: Annotated[float, typer.Option("--lr", help="Adam's learning rate.")] = 1e-4,
    crop: Annotated[
        str | None, typer.Option("--crop", help="Random crop HEIGHTxWIDTH per step (e.g. 96x128).")
    ] = None,
    losses: Annotated[
        str,
        typer.Option("--losses", help="gd+sm (fast, the default) or all (the four terms)."),
    ] = "gd+sm",
    proxy: Annotated[
        str,
        typer.Option(
            "--proxy",
            help="Sparse labels from a classical matcher's confident matches: sgbm-voxel "
            "(SGBM against the voxel sum), edge-sgbm, or none (the paper's losses alone).",
        ),
    ] = "sgbm-voxel",
    proxy_weight: Annotated[
        float, typer.Option("--proxy-weight", help="The proxy term's weight.")
    ] = 0.3,
    proxy_agreement_px: Annotated[
        str,
        typer.Option(
            "--proxy-agreement-px",
            help="Keep a frame's proxy labels only where the matcher's results on all of its "
            "event windows agree within this many pixels (their median); off: each window "
            "keeps its own.",
        ),
    ] = "1",
    proxy_net_agreement_px: Annotated[
        str,
        typer.Option(
            "--proxy-net-agreement-px",
            help="Keep a proxy label only where it lies within this many pixels of MODEL's "
            "own prediction for that window (off: no such check).",
        ),
    ] = "off",
    seed: Annotated[int, typer.Option("--seed", help="Crops' and batches' seed.")] = 0,
    assume_image_size: Annotated[
        bool,
        typer.Option(
            "--assume-image-size",
            help="The events file stores no sensor size (.npy, text): take the image's.",
        ),
    ] = False,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
) -> None:
    """Adapt MODEL to your rig without labels (the paper's self-supervised losses, plus
    confident SGBM matches as sparse labels unless --proxy none) and write
    RUN/model.safetensors + model.json, which `evstereo predict --model RUN` loads."""
    from evstereo.errors import ConfigError, FormatError
    from evstereo.events import read
    from evstereo.train.adapt import AdaptConfig, AdaptSample, adapt, save_adapted
    from evstereo.viz import read_png

    images = left_images(left)
    if not events.is_file():
        raise FormatError(f"no events file at {events}")
    first = read_png(images[0])
    size = {"height": first.shape[0], "width": first.shape[1]} if assume_image_size else {}
    stream = read(events, **size)
    if len(stream) == 0:
        raise ConfigError(f"{events} holds no events; there is nothing to adapt to")
    instants = list(t_end_us or [])
    if not instants and len(images) == 1:
        instants = [int(stream.t[-1]) + 1]
    if len(instants) != len(images):
        raise ConfigError(
            f"{len(images)} left image(s) need as many --t-end-us values (one per image, in "
            f"name order), got {len(instants)}"
        )
    samples = [
        AdaptSample(left=read_png(path), events=stream, t_end_us=int(t))
        for path, t in zip(images, instants, strict=True)
    ]
    config = AdaptConfig(
        steps=steps,
        minutes=minutes,
        lr=lr,
        crop=parse_crop(crop),
        losses=losses,
        seed=seed,
        proxy=proxy,
        proxy_weight=proxy_weight,
        proxy_agreement_px=parse_agreement(proxy_agreement_px),
        proxy_net_agreement_px=parse_agreement(proxy_net_agreement_px, "--proxy-net-agreement-px"),
    )
    result = adapt(model, samples, config, device=device)
    weights = save_adapted(result, out, command=command_line())
    typer.echo(
        f"adapted {model} on {len(images)} frame(s) ({result.pairs} training pairs): "
        f"{result.steps} steps in {result.seconds:.0f} s, loss {result.first_terms['total']:.4f} "
        f"-> {result.last_terms['total']:.4f}; weights {weights} (use --model {out})"
    )
