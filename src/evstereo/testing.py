"""Helpers for tests of code that uses evstereo: seeded synthetic events."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evstereo.events import Events


def random_events(
    rng: np.random.Generator,
    n: int = 1000,
    height: int = 20,
    width: int = 30,
    span_us: int = 50_000,
) -> Events:
    """``n`` uniformly random events, sorted by time, on a ``height`` x ``width`` sensor.

    Examples:
        >>> ev = random_events(np.random.default_rng(0), n=10)
        >>> len(ev), ev.sensor_size
        (10, (20, 30))
    """
    t = np.sort(rng.integers(0, span_us, n)).astype(np.int64)
    return Events(
        x=rng.integers(0, width, n),
        y=rng.integers(0, height, n),
        t=t,
        p=rng.choice(np.array([-1, 1], dtype=np.int8), n),
        height=height,
        width=width,
    )


def tiny_stereo_run(
    folder: str | Path,
    *,
    seed: int = 0,
    right_input: str = "voxel",
    num_bins: int = 5,
    window_ms: float | None = None,
) -> Path:
    """Write the run folder of a tiny untrained AANet-style net fed the voxel grid
    (``num_bins`` bins, 16 px range; ``model.safetensors`` and its card, which records
    ``window_ms`` when given) and return ``folder``: a model that every command taking
    ``--model RUN`` loads in a fraction of a second. ``right_input="gray"`` makes an
    intensity-intensity net instead (right input the right gray image).

    Examples:
        >>> import tempfile
        >>> run = tiny_stereo_run(Path(tempfile.mkdtemp()) / "run")
        >>> sorted(p.name for p in run.iterdir())
        ['model.json', 'model.safetensors']
    """
    import torch  # heavy: only the callers of this helper pay for it

    from evstereo.stereo import AANetOptions, Modality, StereoConfig, build
    from evstereo.stereo.weights import WEIGHTS_NAME, save_stereo_weights

    torch.manual_seed(seed)
    net = build(
        StereoConfig(
            max_disp_px=16,
            right_modality=Modality("voxel", num_bins)
            if right_input == "voxel"
            else Modality("image", 1),
            stem_width=4,
            widths=(4, 4, 4),
            feature_width=4,
            refinement_scales=(2,),
            refinement_width=4,
            aanet=AANetOptions(num_fusions=1, num_deformable=0),
        )
    )
    run = Path(folder)
    data: dict = {"right_input": right_input}
    if right_input == "voxel" and (num_bins != 5 or window_ms is not None):
        data["num_bins"] = num_bins
    if window_ms is not None:
        data["window_ms"] = window_ms
    card = {"command": "pytest", "data": data, "seed": seed, "metrics": {}}
    save_stereo_weights(net, run / WEIGHTS_NAME, card)
    return run
