"""The synthetic stereo sequences of ``evstereo simulate`` as a torch Dataset.

A sample is one left frame of one sequence with the right events of the window before it
(layout of the files: ``docs/synthetic-data.md``). Keys and shapes:

=================  ===================  =========================================================
key                type / shape         content
=================  ===================  =========================================================
left               (3, H, W) float32    sharp left RGB in [0, 1] at ``t_us``
left_blurred       (3, H, W) float32    the same frame with exposure blur
right_events       Events               right events with ``t_us - window <= t < t_us``
right_voxel        (B, H, W) float32    E2VID voxel grid of those events over the window
disparity_left     (1, H, W) float32    D^l in pixels, NaN invalid (ground truth only)
disparity_right    (1, H, W) float32    D^r in pixels, NaN invalid (ground truth only)
right_gray         (1, H, W) float32    right sensor's linear gray frame at ``t_us`` (g.t. only)
t_us               int                  the left frame time, microseconds
sequence           str                  sequence name (``seq_00000``)
frame_index        int                  frame index inside the sequence
=================  ===================  =========================================================

With ``history_windows=K > 0`` a sample also holds ``right_voxel_history`` ``(K, B, H, W)``
float32: the voxel grids of the ``K`` windows of the same length just before the frame's own,
oldest first, which a recurrent reconstructor steps through to warm its state up.

With ``with_ground_truth=False`` the ground-truth keys are absent, so self-supervised code
cannot read them by mistake.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from evstereo.errors import FormatError

FORMAT_NAME = "evstereo-synthetic-stereo"
GROUND_TRUTH_KEYS = ("disparity_left", "disparity_right", "right_gray")
HISTORY_KEY = "right_voxel_history"
"""The sample key of the voxel grids before the frame's own window (``history_windows``)."""


class SyntheticStereo(Dataset):
    """Samples of a folder written by ``evstereo simulate``.

    Args:
        root: the folder with ``index.json`` and ``seq_XXXXX.h5``.
        with_ground_truth: include ``disparity_left``, ``disparity_right`` and ``right_gray``.
        num_bins: voxel grid bins ``B``.
        window_ms: length of the event window before each left frame, milliseconds.
        normalize_voxel: normalise the voxel grid's non-zero cells (mean 0, std 1).
        history_windows: ``K``, the number of earlier windows (each ``window_ms`` long, just
            before the frame's own window) whose voxel grids go under
            ``right_voxel_history``; 0 (the default) leaves the key out. Windows before the
            first simulated time are empty (zero voxels), as a stream's start is.
        sequences: indices (into ``index.json``'s list) of the sequences to use; all by default.
        frames: frame indices to use in every sequence (negative counts from the end); all by
            default. Frames whose window starts before the first simulated time are skipped.

    Raises:
        FormatError: the folder, its ``index.json`` or a sequence file is missing or corrupt.

    Examples:
        >>> ds = SyntheticStereo("data/synth-target-test")  # doctest: +SKIP
        >>> ds[0]["right_voxel"].shape  # doctest: +SKIP
        torch.Size([5, 128, 160])
    """

    def __init__(
        self,
        root: str | Path,
        *,
        with_ground_truth: bool = True,
        num_bins: int = 5,
        window_ms: float = 50.0,
        normalize_voxel: bool = True,
        history_windows: int = 0,
        sequences: Sequence[int] | None = None,
        frames: Sequence[int] | None = None,
    ) -> None:
        self.root = Path(root)
        self.with_ground_truth = bool(with_ground_truth)
        self.num_bins = int(num_bins)
        self.window_us = round(float(window_ms) * 1e3)
        self.normalize_voxel = bool(normalize_voxel)
        self.history_windows = int(history_windows)
        if self.history_windows < 0:
            raise ValueError(f"history_windows must be >= 0, got {history_windows}")
        if self.num_bins < 1:
            raise ValueError(f"num_bins must be >= 1, got {num_bins}")
        if self.window_us <= 0:
            raise ValueError(f"window_ms must be > 0, got {window_ms}")
        self.index = _read_index(self.root)
        entries = self.index["sequences"]
        chosen = range(len(entries)) if sequences is None else list(sequences)
        self._files: list[Path] = []
        self._frame_t: list[np.ndarray] = []
        self.samples: list[tuple[int, int]] = []
        for i in chosen:
            if not 0 <= int(i) < len(entries):
                raise ValueError(f"sequence index {i} outside [0, {len(entries)})")
            path = self.root / str(entries[int(i)]["file"])
            frame_t, height, width = _read_header(path)
            seq = len(self._files)
            self._files.append(path)
            self._frame_t.append(frame_t)
            self.height, self.width = height, width
            picked = (
                range(len(frame_t)) if frames is None else [int(k) % len(frame_t) for k in frames]
            )
            self.samples.extend((seq, k) for k in picked if frame_t[k] - self.window_us >= 0)

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, item: int) -> dict[str, Any]:
        import h5py

        from evstereo.events.io.dsec import DsecEventsFile
        from evstereo.events.representations import voxel_windows

        seq, k = self.samples[item]
        path = self._files[seq]
        t_us = int(self._frame_t[seq][k])
        t0 = t_us - self.window_us
        try:
            with h5py.File(path, "r") as f:
                sample: dict[str, Any] = {
                    "left": _rgb(f["left/sharp"][k]),
                    "left_blurred": _rgb(f["left/blurred"][k]),
                }
                events = DsecEventsFile(f).read(t0 - self.history_windows * self.window_us, t_us)
                if self.with_ground_truth:
                    sample["disparity_left"] = _plane(f["disparity/left"][k])
                    sample["disparity_right"] = _plane(f["disparity/right"][k])
                    sample["right_gray"] = _plane(f["right/gray"][k])
        except (OSError, KeyError) as exc:
            if isinstance(exc, FormatError):
                raise
            raise FormatError(f"{path}: cannot read frame {k}: {exc}") from exc

        # oldest first; the last is the frame's own window [t0, t_us)
        voxels = torch.from_numpy(
            voxel_windows(
                events,
                t_us,
                self.window_us,
                self.history_windows + 1,
                self.num_bins,
                normalize=self.normalize_voxel,
            )
        )
        sample["right_events"] = events.window(t0, t_us) if self.history_windows else events
        sample["right_voxel"] = voxels[-1]
        if self.history_windows:
            sample[HISTORY_KEY] = voxels[:-1]
        sample["t_us"] = t_us
        sample["sequence"] = path.stem
        sample["frame_index"] = k
        return sample


def collate(batch: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Stack a list of samples: tensors to ``(N, ...)``, ints to an int64 tensor ``(N,)``,
    Events and strings to lists.

    Raises:
        ValueError: an empty batch or samples with different keys.
    """
    if not batch:
        raise ValueError("collate needs at least one sample")
    keys = list(batch[0])
    for sample in batch[1:]:
        if list(sample) != keys:
            raise ValueError(f"samples have different keys: {keys} and {list(sample)}")
    out: dict[str, Any] = {}
    for key in keys:
        values = [sample[key] for sample in batch]
        if isinstance(values[0], torch.Tensor):
            out[key] = torch.stack(values)
        elif isinstance(values[0], (int, np.integer)) and not isinstance(values[0], bool):
            out[key] = torch.tensor([int(v) for v in values], dtype=torch.int64)
        else:
            out[key] = list(values)
    return out


def _read_index(root: Path) -> dict[str, Any]:
    hint = "generate it with `evstereo simulate --config configs/sim/<name>.yaml --out DIR`"
    if not root.is_dir():
        raise FormatError(f"synthetic data folder {root} does not exist; {hint}")
    index_path = root / "index.json"
    if not index_path.is_file():
        raise FormatError(f"{root} has no index.json, so it is not a synthetic data set; {hint}")
    try:
        index = json.loads(index_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FormatError(f"{index_path} is not valid JSON ({exc}); regenerate the folder") from exc
    if not isinstance(index, dict) or not isinstance(index.get("sequences"), list):
        raise FormatError(f"{index_path} must hold a mapping with a 'sequences' list")
    if index.get("format") != FORMAT_NAME:
        raise FormatError(
            f"{index_path} has format {index.get('format')!r}, expected {FORMAT_NAME!r}"
        )
    for entry in index["sequences"]:
        if not isinstance(entry, dict) or "file" not in entry:
            raise FormatError(f"{index_path}: every sequence entry needs a 'file', got {entry!r}")
    return index


def _read_header(path: Path) -> tuple[np.ndarray, int, int]:
    """``(frame_t_us (T,), H, W)`` of one sequence file, checking its layout."""
    import h5py

    if not path.is_file():
        raise FormatError(f"sequence file {path} listed in index.json is missing")
    try:
        with h5py.File(path, "r") as f:
            missing = [
                key
                for key in (
                    "frame_t_us",
                    "left/sharp",
                    "left/blurred",
                    "right/gray",
                    "disparity/left",
                    "disparity/right",
                    "events/t",
                    "ms_to_idx",
                )
                if key not in f
            ]
            if missing:
                raise FormatError(f"{path} misses {missing} of the synthetic sequence layout")
            frame_t = np.asarray(f["frame_t_us"][()], np.int64)
            T, H, W, _ = f["left/sharp"].shape
    except FormatError:
        raise
    except OSError as exc:
        raise FormatError(f"{path} is not a readable HDF5 file: {exc}") from exc
    if len(frame_t) != T:
        raise FormatError(f"{path}: {len(frame_t)} frame times for {T} left frames")
    return frame_t, int(H), int(W)


def _rgb(image: np.ndarray) -> torch.Tensor:
    """uint8 ``(H, W, 3)`` to float32 ``(3, H, W)`` in [0, 1]."""
    array = np.asarray(image, np.float32) / 255.0
    return torch.from_numpy(np.ascontiguousarray(array.transpose(2, 0, 1)))


def _plane(image: np.ndarray) -> torch.Tensor:
    """``(H, W)`` to float32 ``(1, H, W)``."""
    return torch.from_numpy(np.ascontiguousarray(np.asarray(image, np.float32)[None]))
