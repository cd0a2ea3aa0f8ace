"""What evaluation, prediction and alignment take: a matcher, and the registry of named ones.

A matcher is anything with the small :class:`Matcher` protocol: a name, a disparity range, the
inputs it needs from a data set (:class:`~evstereo.inputs.ModelInputs`: bins, window, history
windows), and two predict methods (a collated batch, one pair). A learned net with its front end
(:class:`~evstereo.pipeline.StereoPipeline`) and SGBM with its right input
(:class:`~evstereo.eval.sgbm_stereo.SgbmStereo`) are matchers.

:func:`build_matcher` resolves a name: a registered matcher (``"sgbm"``, ``"edge-sgbm"``; add one with
:func:`register_matcher`), else a stereo model's name, run folder or weights path, which
``+guided`` turns into the model guided by SGBM's confident matches (:mod:`evstereo.eval.guided`).

Examples:
    >>> sorted(known_matchers())
    ['edge-sgbm', 'sgbm']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import torch

from evstereo.errors import ConfigError
from evstereo.eval.edge_sgbm import EdgeSgbm
from evstereo.eval.guided import GuidedMatcher, split_guided
from evstereo.eval.sgbm_stereo import SgbmStereo
from evstereo.pipeline import StereoPipeline
from evstereo.registry import Registry

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.inputs import ModelInputs


class Matcher(Protocol):
    """The protocol every matcher keeps.

    Attributes:
        name: how reports name it.
        max_disp_px: its disparity search range, pixels.
        inputs: what it needs from a data set (bins, window, history windows) and its right
            input's label (``inputs.describe()``).
    """

    name: str
    max_disp_px: float
    inputs: ModelInputs

    def describe(self) -> str:
        """A one-line label for reports."""
        ...

    def disparity_batch(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """``D^l`` ``(N, 1, H, W)`` float32 pixels (NaN invalid allowed) of a collated
        :class:`~evstereo.data.SyntheticStereo` batch."""
        ...

    def disparity(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> np.ndarray:
        """``D^l`` ``(H, W)`` float32 pixels (NaN invalid allowed) of one rectified pair."""
        ...


MatcherFactory = Callable[..., Matcher]
"""``factory(*, device, right, recon_history, recon_weights, max_disp_px) -> Matcher``."""

MATCHERS: Registry[MatcherFactory] = Registry("matcher")
"""Named matchers other than the stereo models (``"sgbm"``, ...)."""


def register_matcher(name: str, factory: MatcherFactory) -> MatcherFactory:
    """Add a named matcher: ``factory(*, device, right, recon_history, recon_weights,
    max_disp_px)`` builds it (options it does not take must be rejected with ConfigError)."""
    return MATCHERS.register(name, factory)


def known_matchers() -> list[str]:
    """The registered matcher names, sorted (stereo models are resolved apart)."""
    return MATCHERS.names()


def _sgbm(
    *,
    device: str | torch.device = "cpu",
    right: str | None = None,
    recon_history: int = 0,
    recon_weights: str | Path | None = None,
    max_disp_px: float | None = None,
) -> SgbmStereo:
    del device  # SGBM runs on the CPU; its reconstructor too
    return SgbmStereo(
        right, max_disp_px=max_disp_px, recon_history=recon_history, recon_weights=recon_weights
    )


def _edge_sgbm(
    *,
    device: str | torch.device = "cpu",
    right: str | None = None,
    recon_history: int = 0,
    recon_weights: str | Path | None = None,
    max_disp_px: float | None = None,
) -> EdgeSgbm:
    del device  # OpenCV on the CPU
    if right is not None or recon_history or recon_weights is not None:
        raise ConfigError(
            "--right, --recon-history and --recon-weights apply to sgbm only: edge-sgbm "
            "always matches the left log-gradient against the right window's event image"
        )
    return EdgeSgbm(**({} if max_disp_px is None else {"max_disp_px": float(max_disp_px)}))


register_matcher("sgbm", _sgbm)
register_matcher("edge-sgbm", _edge_sgbm)


def build_matcher(
    name_or_path: str | Path | Matcher,
    *,
    device: str | torch.device = "cpu",
    right: str | None = None,
    recon_history: int = 0,
    recon_weights: str | Path | None = None,
    max_disp_px: float | None = None,
    precision: str = "float32",
) -> Matcher:
    """The matcher ``name_or_path`` names.

    Args:
        name_or_path: a matcher (returned as it is), a registered name (``"sgbm"``), a
            stereo model's shipped name, run folder or ``.safetensors`` path
            (:meth:`StereoPipeline.load`), or one of those with ``+guided`` (the model guided
            by ``sgbm-voxel`` matches: :mod:`evstereo.eval.guided`).
        device: where a stereo model runs.
        right, recon_history, recon_weights: a classical matcher's right input
            (``gray``, ``voxel``, ``recon:<name>``), its history windows and reconstruction
            weights; a stereo model takes them from its card.
        max_disp_px: a classical matcher's search range.
        precision: a stereo model's (:class:`StereoPipeline`: ``float32`` or ``bfloat16``).

    Raises:
        ConfigError: right-input options given for a stereo model; a precision other than
            float32 for a classical matcher, or an unknown one.
        WeightsError: no model of that name or path.
    """
    options = right is not None or recon_history or recon_weights is not None
    if not isinstance(name_or_path, (str, Path)):
        if options:
            raise ConfigError(
                "--right, --recon-history and --recon-weights apply to a named matcher "
                f"({known_matchers()}); {name_or_path!r} takes its right input as built"
            )
        return name_or_path
    text = str(name_or_path)
    if isinstance(name_or_path, str) and text in MATCHERS:
        if precision != "float32":
            raise ConfigError(
                f"--precision {precision} applies to a stereo model; {text!r} is a classical "
                "matcher and runs in float32"
            )
        return MATCHERS.get(text)(
            device=device,
            right=right,
            recon_history=recon_history,
            recon_weights=recon_weights,
            max_disp_px=max_disp_px,
        )
    if options:
        raise ConfigError(
            "--right, --recon-history and --recon-weights apply to sgbm only; a model's right "
            "input is in its card"
        )
    guided = split_guided(text) if isinstance(name_or_path, str) else None
    if guided is not None:
        return GuidedMatcher(StereoPipeline.load(guided, device=device, precision=precision))
    return StereoPipeline.load(name_or_path, device=device, precision=precision)


__all__ = [
    "MATCHERS",
    "Matcher",
    "MatcherFactory",
    "build_matcher",
    "known_matchers",
    "register_matcher",
]
