"""Training and evaluation data of the reconstruction nets: right-view event streams with the
sharp right gray frames as targets.

A sequence file of ``evstereo simulate`` (``docs/synthetic-data.md``) holds the right events in
the DSEC layout at the file root, ``frame_t_us`` ``(T,)`` and ``right/gray`` ``(T, H, W)``
(the right sensor's linear value at each frame time). A training *clip* is ``n`` targets of one
sequence, ``stride`` frames apart, with the voxel grid of the events between consecutive
targets; the first target's window starts ``stride`` frames earlier (at the stream's start for
the first frame), as :meth:`evstereo.recon.Reconstructor.reconstruct` cuts its windows.

Randomness: clip ``k`` of a run draws from ``np.random.SeedSequence([seed, k, j])`` for batch
slot ``j``, so a clip depends only on its number (resuming needs no sampler state).

Glossary: ``N`` batch, ``L`` frames of a clip, ``B`` time bins, ``H``, ``W`` rows and columns.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import torch

from evstereo.errors import ConfigError, FormatError
from evstereo.events import read, to_voxel_grid
from evstereo.events.container import Events


@dataclass(frozen=True)
class ReconSequence:
    """One right-view stream with its ground-truth frames.

    Attributes:
        name: ``<folder>/<seq_XXXXX>``.
        frame_t_us: ``(T,)`` int64 target times, microseconds, increasing.
        targets: ``(T, H, W)`` float32 in [0, 1], the sharp right gray frames.
        events: the right events from the stream's start to the last target time.
    """

    name: str
    frame_t_us: np.ndarray
    targets: np.ndarray
    events: Events

    def window_start_us(self, index: int, stride: int) -> int:
        """Start of the event window of target ``index`` when targets are ``stride`` apart."""
        if index - stride >= 0:
            return int(self.frame_t_us[index - stride])
        return min(0, int(self.frame_t_us[0]))


def sequence_files(root: str | Path) -> list[Path]:
    """The ``seq_*.h5`` files of a folder written by ``evstereo simulate``, in index order.

    Raises:
        FormatError: the folder or its ``index.json`` is missing or lists no sequence.
    """
    root = Path(root)
    index_path = root / "index.json"
    if not index_path.is_file():
        raise FormatError(
            f"{root} is not a synthetic data set: {index_path} is missing (make one with "
            "`evstereo simulate`)"
        )
    try:
        index = json.loads(index_path.read_text(encoding="utf-8"))
        files = [root / entry["file"] for entry in index["sequences"]]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise FormatError(f"{index_path} is not a valid index: {exc}") from exc
    if not files:
        raise FormatError(f"{index_path} lists no sequences")
    return files


def read_sequence(path: str | Path) -> ReconSequence:
    """Read the right events, frame times and right gray frames of one sequence file.

    Raises:
        FormatError: the file is missing or lacks ``frame_t_us`` / ``right/gray``.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"sequence file {path} does not exist")
    try:
        with h5py.File(path, "r") as f:
            frame_t = np.asarray(f["frame_t_us"][()], dtype=np.int64)
            targets = np.asarray(f["right/gray"][()], dtype=np.float32)
            height, width = int(f.attrs["height"]), int(f.attrs["width"])
    except (OSError, KeyError) as exc:
        raise FormatError(
            f"{path} is not a synthetic sequence file (needs frame_t_us, right/gray and the "
            f"height/width attributes): {exc}"
        ) from exc
    if targets.shape != (len(frame_t), height, width):
        raise FormatError(
            f"{path}: right/gray has shape {targets.shape}, expected "
            f"{(len(frame_t), height, width)}"
        )
    events = read(path, format="dsec", height=height, width=width)
    return ReconSequence(f"{path.parent.name}/{path.stem}", frame_t, targets, events)


def load_sequences(roots: str | Path | list[str | Path], limit: int | None = None) -> list:
    """All sequences of one or several data set folders (at most ``limit`` from each)."""
    if isinstance(roots, (str, Path)):
        roots = [roots]
    out: list[ReconSequence] = []
    for root in roots:
        files = sequence_files(root)
        out.extend(read_sequence(p) for p in files[: limit if limit is not None else None])
    return out


def window_voxel(events: Events, t_start_us: int, t_end_us: int, num_bins: int) -> np.ndarray:
    """The normalised ``(B, H, W)`` float32 voxel grid of ``t_start_us <= t < t_end_us``.

    The same grid :meth:`evstereo.recon.Reconstructor.voxel_for` builds (zeros for an empty
    window).
    """
    window = events.window(int(t_start_us), int(t_end_us))
    if len(window) == 0 or t_end_us <= t_start_us:
        return np.zeros((num_bins, events.height, events.width), np.float32)
    grid = to_voxel_grid(
        window, num_bins, normalize=True, t_start_us=int(t_start_us), t_end_us=int(t_end_us)
    )
    return np.asarray(grid, dtype=np.float32)


@dataclass(frozen=True)
class ClipSpec:
    """How training clips are cut and augmented.

    Attributes:
        frames: targets per clip ``L``.
        num_bins: voxel bins ``B``.
        crop: ``(height, width)`` random crop, or None for full frames.
        strides: frame strides drawn uniformly per clip (longer event windows).
        hflip, vflip: random horizontal / vertical flips (probability 1/2 each).
        voxel_scale: ``(low, high)`` range of a global factor on the voxel.
        polarity_imbalance: the positive cells are scaled by ``1 + a``, the negative ones by
            ``1 - a``, ``a`` uniform in ``[-polarity_imbalance, polarity_imbalance]`` (unequal
            ON / OFF contrast thresholds).
    """

    frames: int
    num_bins: int
    crop: tuple[int, int] | None = None
    strides: tuple[int, ...] = (1,)
    hflip: bool = True
    vflip: bool = True
    voxel_scale: tuple[float, float] = (1.0, 1.0)
    polarity_imbalance: float = 0.0


class ClipSampler:
    """Random training clips of a list of sequences, reproducible by clip number.

    Args:
        sequences: the streams (all of one size).
        spec: clip length and augmentation.
        seed: the run's seed.

    Raises:
        ConfigError: no sequence is long enough for any stride, or the crop is larger than the
            frames.
    """

    def __init__(self, sequences: list[ReconSequence], spec: ClipSpec, seed: int) -> None:
        if not sequences:
            raise ConfigError("the reconstruction trainer needs at least one sequence")
        self.sequences = sequences
        self.spec = spec
        self.seed = int(seed)
        height, width = sequences[0].targets.shape[1:]
        sizes = {s.targets.shape[1:] for s in sequences}
        if len(sizes) != 1:
            raise ConfigError(f"training sequences must share one size, got {sorted(sizes)}")
        if spec.crop is not None and (spec.crop[0] > height or spec.crop[1] > width):
            raise ConfigError(f"crop {spec.crop} is larger than the frames ({height}, {width})")
        # (sequence, stride) pairs with at least one valid start
        self.choices = [
            (i, s)
            for i, seq in enumerate(sequences)
            for s in spec.strides
            if len(seq.frame_t_us) >= 1 + s * (spec.frames - 1)
        ]
        if not self.choices:
            longest = max(len(s.frame_t_us) for s in sequences)
            raise ConfigError(
                f"no sequence has {spec.frames} targets at strides {list(spec.strides)} "
                f"(the longest has {longest} frames); shorten the clip"
            )

    def clip(self, index: int, slot: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Clip ``index`` for batch slot ``slot``.

        Returns:
            ``voxels (L, B, h, w)`` and ``targets (L, 1, h, w)`` float32.
        """
        spec = self.spec
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(index), int(slot)]))
        seq_index, stride = self.choices[int(rng.integers(len(self.choices)))]
        seq = self.sequences[seq_index]
        last_start = len(seq.frame_t_us) - 1 - stride * (spec.frames - 1)
        start = int(rng.integers(last_start + 1))
        frames = start + stride * np.arange(spec.frames)
        voxels = np.stack(
            [
                window_voxel(
                    seq.events,
                    seq.window_start_us(int(k), stride),
                    int(seq.frame_t_us[k]),
                    spec.num_bins,
                )
                for k in frames
            ]
        )  # (L, B, H, W)
        targets = seq.targets[frames][:, None]  # (L, 1, H, W)
        height, width = targets.shape[-2:]
        if spec.crop is not None:
            ch, cw = spec.crop
            y0, x0 = int(rng.integers(height - ch + 1)), int(rng.integers(width - cw + 1))
            voxels = voxels[..., y0 : y0 + ch, x0 : x0 + cw]
            targets = targets[..., y0 : y0 + ch, x0 : x0 + cw]
        if spec.hflip and rng.random() < 0.5:
            voxels, targets = voxels[..., ::-1], targets[..., ::-1]
        if spec.vflip and rng.random() < 0.5:
            voxels, targets = voxels[..., ::-1, :], targets[..., ::-1, :]
        scale = rng.uniform(*spec.voxel_scale)
        imbalance = rng.uniform(-spec.polarity_imbalance, spec.polarity_imbalance)
        factor = np.where(voxels > 0, scale * (1.0 + imbalance), scale * (1.0 - imbalance))
        voxels = (voxels * factor).astype(np.float32)
        return np.ascontiguousarray(voxels), np.ascontiguousarray(targets, dtype=np.float32)

    def batch(self, index: int, batch_size: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Batch ``index``: ``voxels (N, L, B, h, w)`` and ``targets (N, L, 1, h, w)``."""
        clips = [self.clip(index, j) for j in range(batch_size)]
        voxels = torch.from_numpy(np.stack([c[0] for c in clips]))
        targets = torch.from_numpy(np.stack([c[1] for c in clips]))
        return voxels, targets
