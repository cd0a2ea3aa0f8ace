"""``evstereo rectify``: rectify an intensity image and an event file with a rig calibration."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from evstereo.cli.app import app
from evstereo.errors import ConfigError

if TYPE_CHECKING:
    from evstereo.rig.rectify import StereoRectification


def parse_size(text: str | None) -> tuple[int, int] | None:
    """``"480x640"`` -> ``(480, 640)`` (height x width)."""
    if text is None:
        return None
    parts = text.lower().replace("×", "x").split("x")
    try:
        height, width = (int(v) for v in parts)
    except ValueError as exc:
        raise ConfigError(f"--size expects HxW such as 480x640, got {text!r}") from exc
    if height <= 0 or width <= 0:
        raise ConfigError(f"--size must be positive, got {text!r}")
    return height, width


@app.command("rectify")
def rectify(
    calib: Annotated[
        Path,
        typer.Option(
            "--calib",
            help="Calibration: DSEC cam_to_cam.yaml, Kalibr camchain, OpenCV stereo YAML/XML/npz.",
        ),
    ],
    left: Annotated[Path, typer.Option("--left", help="Raw image of the left (intensity) camera.")],
    events: Annotated[
        Path,
        typer.Option(
            "--events", help="Raw event file of the right (event) camera, any readable format."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    size: Annotated[
        str | None, typer.Option("--size", help="Rectified size HxW (default: the event camera's).")
    ] = None,
    left_cam: Annotated[
        str | None,
        typer.Option(
            "--left-cam", help="The intensity camera's name in the calibration (DSEC: cam1)."
        ),
    ] = None,
    right_cam: Annotated[
        str | None,
        typer.Option("--right-cam", help="The event camera's name (DSEC: cam3; cam0 with --swap)."),
    ] = None,
    alpha: Annotated[
        float,
        typer.Option(help="0: crop to the region both cameras see; 1: keep every source pixel."),
    ] = 0.0,
    subpixel: Annotated[
        bool, typer.Option(help="Also write the sub-pixel event positions (events_subpixel.npz).")
    ] = False,
    swap: Annotated[
        bool,
        typer.Option(
            "--swap",
            help="The event camera sits left of the intensity camera: mirror both rectified "
            "views so that it becomes the right view (a disparity predicted on them maps back "
            "by mirroring its columns).",
        ),
    ] = False,
) -> None:
    """Rectify an intensity image and an event stream onto one stereo pair.

    Writes left_rectified.png, events_rectified.h5 (DSEC layout), epipolar_check.png and
    rectification.json (K, R1, R2, P1, P2, Q, baseline, mirrored) into OUT. Sizes are HxW.
    """
    import numpy as np

    from evstereo.events.io import read as read_events
    from evstereo.events.io import write as write_events
    from evstereo.fileio import (
        atomic_path,
        check_output_folder,
        write_bytes_atomic,
        write_text_atomic,
    )
    from evstereo.rig import load_image, read_rig, rectify_events, rectify_image, rectify_pair
    from evstereo.rig.overlay import encode_png, epipolar_check_image

    check_output_folder(out)
    rig = read_rig(calib)
    rect = rectify_pair(rig, left_cam, right_cam, size=parse_size(size), alpha=alpha, swap=swap)
    image = load_image(left, gray=False)
    left_rect = rectify_image(image, rect, "left")
    raw_events = read_events(events, height=rect.right.height, width=rect.right.width)
    moved = rectify_events(raw_events, rect, subpixel=True)
    out.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(
        out / "left_rectified.png",
        encode_png((np.clip(left_rect, 0, 1) * 255 + 0.5).astype(np.uint8)),
    )
    write_events(moved.to_events(), out / "events_rectified.h5", format="dsec")
    write_bytes_atomic(
        out / "epipolar_check.png", encode_png(epipolar_check_image(left_rect, moved))
    )
    if subpixel:
        with atomic_path(out / "events_subpixel.npz") as tmp, open(tmp, "wb") as handle:
            np.savez(handle, x=moved.x, y=moved.y, t=moved.t, p=moved.p, index=moved.index)
    summary = {
        "left": rect.left.name,
        "right": rect.right.name,
        "height": rect.height,
        "width": rect.width,
        "baseline": rect.baseline,
        "mirrored": rect.mirrored,
        "focal_px": rect.focal_px,
        **{name: getattr(rect, name).tolist() for name in ("K", "R1", "R2", "P1", "P2", "Q")},
        "events_in": len(raw_events),
        "events_kept": len(moved),
    }
    write_text_atomic(out / "rectification.json", json.dumps(summary, indent=2) + "\n")
    typer.echo(summary_line(rect, len(moved), len(raw_events), out))


def summary_line(rect: StereoRectification, kept: int, total: int, out: Path) -> str:
    """The line ``evstereo rectify`` prints; every size HxW, as ``--size`` takes it."""
    mirrored = ", both views mirrored (--swap)" if rect.mirrored else ""
    return (
        f"rectified {rect.left.name} (HxW {rect.left.height}x{rect.left.width}) and "
        f"{rect.right.name} (HxW {rect.right.height}x{rect.right.width}) to HxW "
        f"{rect.height}x{rect.width}{mirrored}, f={rect.focal_px:.1f} px, baseline "
        f"{rect.baseline:.4f}; kept {kept}/{total} events; wrote {out}"
    )
