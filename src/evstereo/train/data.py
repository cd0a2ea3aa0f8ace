"""Training data (``to_gray`` and ``right_key`` are re-exported from their low-level modules): the samples a step sees, random crops, and a resumable, sharded batch sampler.

Every random choice of the data pipeline is a function of ``(seed, epoch, position)``: the
sampler's permutation of an epoch comes from ``default_rng([seed, epoch])`` and each sample's
crop from ``default_rng([seed, epoch, rank, position])``. So the batch of step ``k`` is the same
whether the run went straight through or was resumed, with any number of DataLoader workers.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from evstereo.data import SyntheticStereo, collate
from evstereo.data.synthetic import GROUND_TRUTH_KEYS, HISTORY_KEY
from evstereo.errors import ConfigError, TrainingError
from evstereo.events.representations import voxel_windows
from evstereo.images import LUMA_WEIGHTS, to_gray
from evstereo.inputs import right_key
from evstereo.sim.natural_pairs import NaturalPairConfig, NaturalPairs, draw_right_events
from evstereo.train.config import DataConfig

__all__ = [
    "LUMA_WEIGHTS",
    "GeneratedSamples",
    "MixedSamples",
    "StepSampler",
    "TrainSamples",
    "check_no_ground_truth",
    "make_train_loader",
    "make_val_loader",
    "right_key",
    "to_gray",
]


class TrainSamples(Dataset):
    """The tensors a training or evaluation step needs, optionally randomly cropped.

    Items are looked up by ``(index, crop_seed)`` tuples (from :class:`StepSampler`) or by a
    plain index (no crop). A sample holds ``left`` ``(C_l, H, W)`` (RGB, or its luminance when
    ``left_channels == 1``), the right input under its :class:`SyntheticStereo` key
    (``right_voxel`` ``(B, H, W)`` or ``right_gray`` ``(1, H, W)``), with ground truth
    ``disparity_left`` / ``disparity_right`` ``(1, H, W)`` (NaN invalid), and ``sequence``,
    ``frame_index``. Without ground truth no ground-truth key is present.

    Args:
        root: a folder of ``evstereo simulate``.
        data: the data config (right input, bins, window, crop, subsets).
        left_channels: 1 or 3.
        with_ground_truth: load the ground-truth keys.
        crop: ``(height, width)`` or ``None``.
        subset: use ``data.sequences`` and ``data.frames`` (training) or all frames.

    Raises:
        ConfigError: a crop larger than the frames, or gray right input without ground truth.
        FormatError: the folder is not a synthetic data set.
    """

    def __init__(
        self,
        root: str | Path,
        data: DataConfig,
        *,
        left_channels: int,
        with_ground_truth: bool,
        crop: tuple[int, int] | None,
        subset: bool = True,
    ) -> None:
        if data.right_input == "gray" and not with_ground_truth:
            raise ConfigError("the right gray frame is ground truth: it needs with_ground_truth")
        self.base = SyntheticStereo(
            root,
            with_ground_truth=with_ground_truth,
            num_bins=data.num_bins,
            window_ms=data.window_ms,
            history_windows=data.history_windows,
            sequences=data.sequences if subset else None,
            frames=data.frames if subset else None,
        )
        if len(self.base) == 0:
            raise ConfigError(f"{root} holds no usable frames (window {data.window_ms} ms)")
        self.left_key = "left" if data.left_frame == "sharp" else "left_blurred"
        self.right_key = right_key(data.right_input)
        self.left_channels = left_channels
        self.with_ground_truth = with_ground_truth
        self.crop = crop
        if crop is not None and (crop[0] > self.base.height or crop[1] > self.base.width):
            raise ConfigError(
                f"data.crop {tuple(crop)} is larger than the frames of {root} "
                f"({self.base.height}x{self.base.width})"
            )

    def __len__(self) -> int:
        return len(self.base)

    def __getitem__(self, item: int | tuple[int, tuple[int, ...]]) -> dict[str, Any]:
        index, crop_seed = item if isinstance(item, tuple) else (item, None)
        raw = self.base[int(index)]
        left = raw[self.left_key]
        sample: dict[str, Any] = {
            "left": to_gray(left) if self.left_channels == 1 else left,
            self.right_key: raw[self.right_key],
        }
        if HISTORY_KEY in raw:
            sample[HISTORY_KEY] = raw[HISTORY_KEY]
        if self.with_ground_truth:
            sample["disparity_left"] = raw["disparity_left"]
            sample["disparity_right"] = raw["disparity_right"]
        if self.crop is not None and crop_seed is not None:
            sample = _crop(sample, self.crop, np.random.default_rng(list(crop_seed)))
        sample["sequence"] = raw["sequence"]
        sample["frame_index"] = raw["frame_index"]
        return sample


GENERATED_RANGE = 0.92
"""The share of the net's disparity range that generated pairs reach (margin for the top)."""

VAL_SEED_OFFSET = 1_000_003
"""Added to the run's seed for the generated validation pairs (a split of their own)."""


class GeneratedSamples(Dataset):
    """Training or validation samples drawn by a generator (``data.generator``), with the
    keys of :class:`TrainSamples`: ``left`` ``(C_l, H, W)``; the right input: ``right_gray``
    ``(1, H, W)``, or ``right_voxel`` ``(B, H, W)`` (and ``right_voxel_history``
    ``(K, B, H, W)`` with ``data.history_windows``) of the events of the right image moving
    into its pose (:func:`~evstereo.sim.natural_pairs.draw_right_events`); with ground truth
    ``disparity_left`` / ``disparity_right`` ``(1, H, W)`` (pixels); ``sequence`` (the
    generator's name) and ``frame_index`` (the item).

    Items are ``(index, seed_tuple)`` (training: a new pair per step and position) or plain
    indices (validation: ``length`` fixed pairs).

    Args:
        data: the data config (``generator``, ``crop`` = the pairs' size, right input, bins,
            window, history).
        left_channels: 1 or 3.
        with_ground_truth: add the disparity maps (the right gray frame is ground truth
            too: ``right_input: gray`` needs it).
        seed: the source's seed (the run's seed; validation adds :data:`VAL_SEED_OFFSET`).
        length: the nominal epoch length.
        max_disp_px: the net's range; pairs reach :data:`GENERATED_RANGE` of it (and less
            than the crop's width).

    Raises:
        ConfigError: an unknown generator, or gray right input without ground truth.
    """

    def __init__(
        self,
        data: DataConfig,
        *,
        left_channels: int,
        with_ground_truth: bool,
        seed: int,
        length: int,
        max_disp_px: float = 48.0,
    ) -> None:
        if data.generator != "natural" or data.crop is None:
            raise ConfigError(f"unknown data.generator {data.generator!r}; known: 'natural'")
        if data.right_input == "gray" and not with_ground_truth:
            raise ConfigError("the right gray frame is ground truth: it needs with_ground_truth")
        height, width = data.crop
        reach = min(GENERATED_RANGE * max_disp_px, width - 1.0)
        config = NaturalPairConfig(height=height, width=width, max_disp_px=reach)
        self.source = NaturalPairs(config, length=length, seed=seed)
        self.data = data
        self.left_channels = left_channels
        self.with_ground_truth = with_ground_truth
        self.window_us = round(data.window_ms * 1e3)

    def __len__(self) -> int:
        return len(self.source)

    def __getitem__(self, item: int | tuple[int, tuple[int, ...]]) -> dict[str, Any]:
        pair = self.source.pair(item)
        left = torch.from_numpy(np.ascontiguousarray(pair.left.transpose(2, 0, 1)))
        index = item[0] if isinstance(item, tuple) else item
        sample: dict[str, Any] = {"left": to_gray(left) if self.left_channels == 1 else left}
        if self.data.right_input == "gray":
            sample["right_gray"] = torch.from_numpy(pair.right[None].copy())
        else:
            windows = self.data.history_windows + 1
            seeds = item[1] if isinstance(item, tuple) else ()
            rng = np.random.default_rng([self.source.seed, int(index), *seeds, 0xE7])
            # a lead-in of one window before the windows the net reads
            duration_ms = (windows + 1) * self.data.window_ms
            events, t_end = draw_right_events(pair.right_scene, rng, duration_ms=duration_ms)
            grids = torch.from_numpy(
                voxel_windows(events, t_end, self.window_us, windows, self.data.num_bins)
            )
            sample["right_voxel"] = grids[-1]
            if self.data.history_windows:
                sample[HISTORY_KEY] = grids[:-1]
        if self.with_ground_truth:
            sample["disparity_left"] = torch.from_numpy(pair.disparity_left[None].copy())
            sample["disparity_right"] = torch.from_numpy(pair.disparity_right[None].copy())
        sample["sequence"] = self.data.generator
        sample["frame_index"] = int(index)
        return sample


class MixedSamples(Dataset):
    """Folder samples and generated ones in one training stream: item ``(index, seed_tuple)``
    comes from the generator with probability ``fraction`` (drawn from the seed tuple, so a
    resumed run sees the same mix), else from the folder. Both give the same keys.

    Args:
        folder: the folder's samples (its length is the epoch's).
        generated: the generator's samples.
        fraction: the generated share, in (0, 1].
    """

    def __init__(self, folder: TrainSamples, generated: GeneratedSamples, fraction: float):
        self.folder, self.generated, self.fraction = folder, generated, float(fraction)

    def __len__(self) -> int:
        return len(self.folder)

    def __getitem__(self, item: tuple[int, tuple[int, ...]]) -> dict[str, Any]:
        index, seeds = item
        if np.random.default_rng([*seeds, 0x313]).random() < self.fraction:
            return self.generated[item]
        return self.folder[item]


def _crop(
    sample: dict[str, Any], size: tuple[int, int], rng: np.random.Generator
) -> dict[str, Any]:
    """Cut every ``(C, H, W)`` tensor of ``sample`` at one random ``size`` window."""
    H, W = sample["left"].shape[-2:]
    h, w = size
    top = int(rng.integers(0, H - h + 1))
    left = int(rng.integers(0, W - w + 1))
    return {k: v[..., top : top + h, left : left + w].contiguous() for k, v in sample.items()}


class StepSampler:
    """An endless, resumable, sharded batch sampler: batch ``k`` is a function of ``k`` alone.

    Epoch ``e`` permutes the ``n`` samples with ``default_rng([seed, e])``, pads the
    permutation to a multiple of ``world_size`` (as ``DistributedSampler``) and gives rank
    ``r`` every ``world_size``-th entry from ``r``; its batches are consecutive runs of
    ``batch_size`` of those (an incomplete last batch is dropped). Each item is
    ``(index, crop_seed)`` with ``crop_seed = (seed, e, r, position)``.

    Args:
        n: dataset length.
        batch_size: samples per batch (per rank).
        seed: the run's seed.
        rank, world_size: this process's shard.
        start_batch: the first batch to yield (a resumed run's step).

    Raises:
        ConfigError: fewer samples per rank than ``batch_size``.
    """

    def __init__(
        self,
        n: int,
        batch_size: int,
        *,
        seed: int,
        rank: int = 0,
        world_size: int = 1,
        start_batch: int = 0,
    ) -> None:
        self.n, self.batch_size, self.seed = int(n), int(batch_size), int(seed)
        self.rank, self.world_size = int(rank), int(world_size)
        self.per_rank = -(-self.n // self.world_size)
        self.batches_per_epoch = self.per_rank // self.batch_size
        if self.batches_per_epoch < 1:
            raise ConfigError(
                f"data.batch_size {batch_size} is larger than the {self.per_rank} samples each "
                f"of the {world_size} process(es) gets from {n}; lower it or add data"
            )
        self.next_batch = int(start_batch)
        self._cached: tuple[int, np.ndarray] | None = None

    def _shard(self, epoch: int) -> np.ndarray:
        if self._cached is None or self._cached[0] != epoch:
            perm = np.random.default_rng([self.seed, epoch]).permutation(self.n)
            total = self.per_rank * self.world_size
            perm = np.concatenate([perm, perm[: total - self.n]]) if total > self.n else perm
            self._cached = (epoch, perm[self.rank :: self.world_size])
        return self._cached[1]

    def batch(self, k: int) -> list[tuple[int, tuple[int, int, int, int]]]:
        """The items of batch ``k`` (0-based over the whole run)."""
        epoch, b = divmod(int(k), self.batches_per_epoch)
        shard = self._shard(epoch)
        start = b * self.batch_size
        return [
            (int(shard[p]), (self.seed, epoch, self.rank, p))
            for p in range(start, start + self.batch_size)
        ]

    def __iter__(self) -> Iterator[list[tuple[int, tuple[int, int, int, int]]]]:
        while True:
            items = self.batch(self.next_batch)
            self.next_batch += 1
            yield items

    def state_dict(self, consumed: int) -> dict[str, int]:
        """The position after ``consumed`` batches, with what defines the sequence."""
        return {
            "next_batch": int(consumed),
            "seed": self.seed,
            "world_size": self.world_size,
            "batch_size": self.batch_size,
            "n": self.n,
        }


def check_no_ground_truth(batch: dict[str, Any]) -> None:
    """Fail loudly when a self-supervised batch carries a ground-truth key."""
    leaked = sorted(set(batch) & set(GROUND_TRUTH_KEYS))
    if leaked:
        raise TrainingError(f"a self-supervised batch holds ground truth {leaked}; it must not")


def make_train_loader(
    dataset: TrainSamples, sampler: StepSampler, *, workers: int, pin_memory: bool = False
) -> DataLoader:
    """A DataLoader over ``dataset`` drawing batches from ``sampler`` (endless)."""
    return DataLoader(
        dataset,
        batch_sampler=sampler,
        num_workers=workers,
        collate_fn=collate,
        pin_memory=pin_memory,
        persistent_workers=workers > 0,
    )


def make_val_loader(dataset: TrainSamples, *, batch_size: int, limit: int | None) -> DataLoader:
    """Sequential full-frame batches over the first ``limit`` samples (all when ``None``)."""
    count = len(dataset) if limit is None else min(limit, len(dataset))
    subset = torch.utils.data.Subset(dataset, range(count))
    return DataLoader(subset, batch_size=batch_size, shuffle=False, collate_fn=collate)
