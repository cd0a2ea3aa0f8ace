"""A stereo model guided by a classical matcher's confident matches: ``<model>+guided``.

SGBM on the left luminance against the signed voxel sum of the same event window
(``sgbm-voxel``, :class:`~evstereo.eval.sgbm_stereo.SgbmStereo` with holes left NaN) keeps a
match only where its uniqueness, left-right and speckle checks pass. Those matches are the hints
of guided matching (:mod:`evstereo.stereo.guidance`): they raise the net's finest matching
scores near them, and the net's aggregation and refinement do the rest. No training, no ground
truth; the model's weights are unchanged. ``build_matcher("default+guided")`` builds one, so
``predict``, ``eval stereo``, ``eval real`` and ``align`` take ``--model default+guided``.

Glossary: ``N`` batch, ``H``, ``W`` rows and columns.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import ConfigError
from evstereo.eval.agreement import agreeing_labels
from evstereo.eval.sgbm_stereo import SgbmStereo
from evstereo.pipeline import StereoPipeline
from evstereo.stereo.guidance import DEFAULT_STRENGTH, DEFAULT_WIDTH, Guidance

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.inputs import ModelInputs

DEFAULT_AGREEMENT_WINDOWS = 1
DEFAULT_AGREEMENT_PX = 1.0
DEFAULT_HINT_BLOCK_PX = 11
DEFAULT_HINT_UNIQUENESS = 5
"""Chosen with the guidance on the validation splits (``scripts/tune_guidance.py``)."""

GUIDED_SUFFIX = "+guided"
"""A model name with this suffix is that model guided by ``sgbm-voxel`` hints."""


def split_guided(name: str) -> str | None:
    """The model of a ``<model>+guided`` name, or None for any other name.

    Examples:
        >>> split_guided("default+guided"), split_guided("default")
        ('default', None)
    """
    if name.endswith(GUIDED_SUFFIX) and len(name) > len(GUIDED_SUFFIX):
        return name[: -len(GUIDED_SUFFIX)]
    return None


def hint_matcher(
    max_disp_px: float,
    block_px: int = DEFAULT_HINT_BLOCK_PX,
    uniqueness: int = DEFAULT_HINT_UNIQUENESS,
) -> SgbmStereo:
    """The matcher of the hints: SGBM of the left luminance against a window's signed voxel
    sum over ``[0, max_disp_px]``, with ``block_px`` and ``uniqueness``, holes of its checks
    left NaN (guided prediction and guided training build it here).

    Raises:
        ConfigError: an even or non-positive block.
    """
    matcher = SgbmStereo("voxel", fill=False, max_disp_px=max_disp_px)
    matcher.sgbm = dataclasses.replace(
        matcher.sgbm, block_size=int(block_px), uniqueness_ratio=int(uniqueness)
    )
    return matcher


class GuidedMatcher:
    """A :class:`StereoPipeline` whose passes are guided by ``sgbm-voxel`` hints.

    Args:
        pipeline: the stereo model (its card gives the window and bins the hints use too).
        strength, width: the guidance (:class:`~evstereo.stereo.guidance.Guidance`).
        agreement_windows: a hint is kept only where SGBM's matches on this many windows
            (the model's window and the ones of the same length before it) all exist and lie
            within ``agreement_px`` of each other (their median); 1 keeps every match of the
            model's window.
        agreement_px: that tolerance, pixels.
        hint_block_px, hint_uniqueness: SGBM's block side (odd, pixels; ``P1``, ``P2`` scale
            with it) and uniqueness ratio (percent) for the hints.

    Raises:
        ConfigError: a model whose right input is the gray frame (there are no events to
            match), guidance outside its range, or an even block.
    """

    def __init__(
        self,
        pipeline: StereoPipeline,
        *,
        strength: float = DEFAULT_STRENGTH,
        width: float = DEFAULT_WIDTH,
        agreement_windows: int = DEFAULT_AGREEMENT_WINDOWS,
        agreement_px: float = DEFAULT_AGREEMENT_PX,
        hint_block_px: int = DEFAULT_HINT_BLOCK_PX,
        hint_uniqueness: int = DEFAULT_HINT_UNIQUENESS,
    ) -> None:
        if int(agreement_windows) != agreement_windows or agreement_windows < 1:
            raise ConfigError(
                f"agreement_windows must be a whole number >= 1, got {agreement_windows}"
            )
        if not agreement_px > 0:
            raise ConfigError(f"agreement_px must be > 0, got {agreement_px}")
        if pipeline.inputs.right == "gray":
            raise ConfigError(
                f"{pipeline.name} is an intensity-intensity model; guidance by sgbm-voxel "
                "needs an event model"
            )
        Guidance(torch.zeros(1, 1, 1, 1), strength, width)  # checks the range
        self.pipeline = pipeline
        self.strength = float(strength)
        self.width = float(width)
        self.agreement_windows = int(agreement_windows)
        self.agreement_px = float(agreement_px)
        self.hint_matcher = hint_matcher(pipeline.max_disp_px, hint_block_px, hint_uniqueness)
        self.name = f"{pipeline.name}{GUIDED_SUFFIX}"

    @property
    def inputs(self) -> ModelInputs:
        """The model's inputs (:class:`~evstereo.inputs.ModelInputs`)."""
        return self.pipeline.inputs

    @property
    def card(self) -> dict[str, Any]:
        """The model's card."""
        return self.pipeline.card

    @property
    def max_disp_px(self) -> int:
        """The model's disparity range, pixels."""
        return self.pipeline.max_disp_px

    @property
    def reconstructor(self):
        """The model's reconstructor (None unless its right input is ``recon``)."""
        return self.pipeline.reconstructor

    @property
    def front_end(self):
        """The model's right-input front end (:class:`~evstereo.inputs.RightInput`)."""
        return self.pipeline.front_end

    def describe(self) -> str:
        """The model's label with the guidance."""
        agreement = (
            f", agreeing over {self.agreement_windows} windows within {self.agreement_px:g} px"
            if self.agreement_windows > 1
            else ""
        )
        sgbm = self.hint_matcher.sgbm
        return (
            f"{self.pipeline.describe()} guided by sgbm-voxel matches (block "
            f"{sgbm.block_size}, uniqueness {sgbm.uniqueness_ratio}; strength "
            f"{self.strength:g}, width {self.width:g}{agreement})"
        )

    def _guidance(self, hints: np.ndarray | torch.Tensor) -> Guidance:
        tensor = torch.as_tensor(np.asarray(hints, np.float32))
        while tensor.ndim < 4:
            tensor = tensor[None]
        return Guidance(tensor, self.strength, self.width)

    def hints_of_windows(
        self, left: np.ndarray, voxels: np.ndarray | torch.Tensor, *, both: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(left-view hints, right-view hints or None)``, each ``(H, W)`` float32 pixels,
        NaN where there is none, of ``voxels`` ``(K, B, H, W)`` (the model's window last).

        Raises:
            ConfigError: fewer windows than ``agreement_windows``.
        """
        windows = np.asarray(voxels, dtype=np.float32)
        if windows.shape[0] < self.agreement_windows:
            raise ConfigError(
                f"hints agree over {self.agreement_windows} windows, but only "
                f"{windows.shape[0]} were given"
            )
        found = [
            self.hint_matcher.match_voxel(left, v, both=both)
            for v in windows[-self.agreement_windows :]
        ]
        views = [[f[0] for f in found]] + ([[f[1] for f in found]] if both else [])
        hints = [v[0] if len(v) == 1 else agreeing_labels(v, self.agreement_px) for v in views]
        return hints[0], hints[1] if both else None

    def hints(
        self,
        left: np.ndarray,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        both: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`hints_of_windows` of one pair's events: the model's window ending at
        ``t_end_us`` and those before it.

        Raises:
            EmptyWindowError: no event in the model's window.
        """
        windows, _ = self.pipeline.windows_of(
            events, t_end_us=t_end_us, window_ms=window_ms, history=self.agreement_windows - 1
        )
        return self.hints_of_windows(left, windows, both=both)

    def predict(
        self,
        left: np.ndarray,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(D^l, D^r)``, each ``(H, W)`` float32 pixels >= 0, as
        :meth:`StereoPipeline.predict`, each view guided by its own hints."""
        hint_left, hint_right = self.hints(left, events, t_end_us=t_end_us, window_ms=window_ms)
        guidance = (self._guidance(hint_left), self._guidance(hint_right))
        return self.pipeline.predict(
            left, events, t_end_us=t_end_us, window_ms=window_ms, guidance=guidance
        )

    def disparity(
        self,
        left: np.ndarray,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> np.ndarray:
        """``D^l`` ``(H, W)`` float32 pixels of one pair, from one guided pass."""
        guidance = self.left_guidance(left, events, t_end_us=t_end_us, window_ms=window_ms)
        return self.pipeline.disparity(
            left, events, t_end_us=t_end_us, window_ms=window_ms, guidance=guidance
        )

    def left_guidance(
        self,
        left: np.ndarray,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> Guidance:
        """The left view's :class:`Guidance` of one pair (:meth:`hints`), for
        :meth:`left_disparity`."""
        hint_left, _ = self.hints(left, events, t_end_us=t_end_us, window_ms=window_ms, both=False)
        return self._guidance(hint_left)

    def left_disparity(
        self, left: torch.Tensor, right: torch.Tensor, *, guidance: Guidance | None = None
    ) -> torch.Tensor:
        """:meth:`StereoPipeline.left_disparity` of prepared inputs, guided by ``guidance``
        (:meth:`left_guidance`; None: unguided)."""
        return self.pipeline.left_disparity(left, right, guidance=guidance)

    def disparity_batch(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """``D^l`` ``(N, 1, H, W)`` float32 pixels of a collated batch, on the model's device;
        the hints come from the batch's own voxel window."""
        current = batch["right_voxel"]  # (N, B, H, W)
        earlier = batch.get(HISTORY_KEY)  # (N, K, B, H, W) or absent
        hints = []
        for i in range(current.shape[0]):
            windows = (
                current[i][None] if earlier is None else torch.cat((earlier[i], current[i][None]))
            )
            image = batch["left"][i].permute(1, 2, 0).numpy()
            hints.append(self.hints_of_windows(image, windows.numpy(), both=False)[0])
        hints = np.stack(hints)[:, None]
        with torch.no_grad():
            left, right = self.pipeline.prepare_batch(batch)
        return self.pipeline.left_disparity(left, right, guidance=self._guidance(hints))

    def __repr__(self) -> str:
        return f"GuidedMatcher({self.describe()})"


__all__ = ["GUIDED_SUFFIX", "GuidedMatcher", "hint_matcher", "split_guided"]
