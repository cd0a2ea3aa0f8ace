"""SGBM as a matcher: :class:`~evstereo.eval.sgbm.SgbmMatcher` with its right input.

The left input is the left frame's luminance; the right input one of:

* ``gray``: the right sensor's gray frame (ground truth of the simulator, an upper-bound-style
  input no event camera gives; for one pair, the right image instead of events);
* ``voxel``: the voxel grid's signed sum over time as an 8-bit image (no reconstruction);
* ``recon:<name>``: a reconstruction of the voxel grid (``filter`` needs no weights; ``e2vid``
  and ``firenet`` need shipped weights), optionally after ``recon_history`` earlier windows.

The default (``None``) is the first learned reconstruction with shipped weights, else ``voxel``.
The voxel grid is the training defaults' (5 bins over 50 ms); the front end is
:class:`~evstereo.inputs.RightInput`. Invalid pixels are NaN.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from evstereo.errors import ConfigError, ShapeError, WeightsError
from evstereo.eval.sgbm import (
    SgbmMatcher,
    fill_invalid_horizontal,
    signed_sum_uint8,
    to_gray_uint8,
)
from evstereo.inputs import ModelInputs, RightInput, event_windows
from evstereo.recon import shipped_weights_path

if TYPE_CHECKING:
    from evstereo.events import Events

SGBM_NUM_BINS = 5
SGBM_WINDOW_MS = 50.0
"""The voxel grid of SGBM's event inputs: the training defaults (5 bins over 50 ms)."""

LEARNED_RECONS = ("firenet", "e2vid")


def default_sgbm_right() -> tuple[str, str]:
    """``(right input, note)``: a learned reconstruction with shipped weights, else ``voxel``."""
    for name in LEARNED_RECONS:
        if shipped_weights_path(name).is_file():
            return f"recon:{name}", f"the shipped {name} reconstruction"
    return "voxel", (
        "no reconstruction weights ship with this copy, so the right input is the voxel grid's "
        "signed sum as an 8-bit image (no reconstruction)"
    )


def parse_right(right: str) -> tuple[str, str | None]:
    """``(kind, reconstructor)`` of ``gray``, ``voxel`` or ``recon:<name>``.

    Raises:
        ConfigError: another form.
    """
    kind, _, name = right.partition(":")
    if kind in ("gray", "voxel") and not name:
        return kind, None
    if kind == "recon" and name:
        return kind, name
    raise ConfigError(f"the right input must be 'gray', 'voxel' or 'recon:<name>', got {right!r}")


def _note(right: str, recon_history: int) -> str:
    if right == "gray":
        return "the right sensor's gray frame: ground truth of the simulator, an upper bound"
    if right == "voxel":
        return "the voxel grid's signed sum as an 8-bit image (no reconstruction)"
    name = right.removeprefix("recon:")
    if not recon_history:
        return f"the {name} reconstruction of the voxel grid (one window, fresh state)"
    return (
        f"the {name} reconstruction of the voxel grid after {recon_history} earlier windows "
        "(recurrent, from a fresh state)"
    )


class SgbmStereo:
    """SGBM with a right input (see the module docstring); a :class:`~evstereo.eval.Matcher`.

    Args:
        right: ``gray``, ``voxel``, ``recon:<name>`` or None (the default right input).
        max_disp_px: the search range (default :class:`SgbmMatcher`'s 48 px).
        recon_history: with ``recon:<name>``, earlier windows the reconstructor steps through.
        recon_weights: with a learned ``recon:<name>``, a ``.safetensors`` file of it to use
            instead of the shipped weights.
        fill: fill SGBM's invalid pixels along the row
            (:func:`~evstereo.eval.sgbm.fill_invalid_horizontal`); by default they stay NaN,
            which the evaluation counts as ``invalid_fraction``.

    Raises:
        ConfigError: a bad right input, or history / weights without a reconstruction.
        WeightsError: a learned reconstruction without weights.
    """

    name = "sgbm"

    def __init__(
        self,
        right: str | None = None,
        *,
        max_disp_px: float | None = None,
        recon_history: int = 0,
        recon_weights: str | Path | None = None,
        fill: bool = False,
    ) -> None:
        if right is None:
            right, self.note = default_sgbm_right()
            kind, recon = parse_right(right)
        else:
            kind, recon = parse_right(right)
            self.note = _note(right, int(recon_history))
        if recon_history < 0 or (recon_history and recon is None):
            raise ConfigError(
                f"recon_history {recon_history} needs a --right recon:<name> input and must be >= 0"
            )
        if recon_weights is not None and recon in (None, "filter"):
            raise ConfigError(
                "recon weights need a --right recon:<name> input with a learned reconstructor "
                f"(e2vid, firenet), not {right!r}"
            )
        if recon_weights is not None:
            self.note += f", weights {recon_weights}"
        # equalise intensity-like inputs only: the signed voxel sum is mostly mid gray
        self.sgbm = SgbmMatcher(
            **({} if max_disp_px is None else {"max_disp_px": float(max_disp_px)}),
            equalize=kind != "voxel",
        )
        self.fill = bool(fill)
        self.inputs = ModelInputs(
            left_channels=1,
            right=kind,  # type: ignore[arg-type]
            num_bins=SGBM_NUM_BINS,
            window_ms=SGBM_WINDOW_MS,
            recon=recon,
            recon_weights=None if recon_weights is None else str(recon_weights),
            recon_history=int(recon_history),
        )
        try:
            self.front_end = RightInput(self.inputs)
        except WeightsError as exc:
            raise WeightsError(
                f"the right input {right!r} needs trained weights: {exc}; use --right voxel "
                "or --right recon:filter"
            ) from exc

    def _match(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """SGBM of one pair, NaN invalid unless ``fill``."""
        disparity = self.sgbm.match(left, right)
        return fill_invalid_horizontal(disparity) if self.fill else disparity

    @property
    def max_disp_px(self) -> float:
        """The search range, pixels."""
        return float(self.sgbm.max_disp_px)

    def describe(self) -> str:
        """``sgbm (<right input>)``."""
        return f"sgbm ({self.inputs.describe()})"

    def report(self) -> dict[str, Any]:
        """The OpenCV parameters and the voxel grid, for evaluation reports."""
        return {
            **self.sgbm.params(),
            "num_bins": self.inputs.num_bins,
            "window_ms": self.inputs.window_ms,
            "recon_history": self.inputs.recon_history,
        }

    def _right_image(self, right: torch.Tensor) -> np.ndarray:
        """``(H, W)`` image SGBM matches of one ``(1, C_r, H, W)`` front-end output."""
        if self.inputs.right == "voxel":
            return signed_sum_uint8(right[0].cpu().numpy())
        return right[0, 0].cpu().numpy()

    def match_voxel(
        self, left: np.ndarray, voxel: np.ndarray | torch.Tensor, *, both: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(D^l, D^r)`` of a left image against one ``(B, H, W)`` voxel grid's signed sum
        (``D^r`` of the mirrored pair; None unless ``both``), each ``(H, W)`` float32, NaN
        invalid unless ``fill``; whatever the matcher's own right input. ``left`` is
        ``(H, W)``, ``(H, W, 1)`` or ``(H, W, 3)``."""
        image = np.asarray(left)
        left8 = to_gray_uint8(image[..., 0] if image.ndim == 3 and image.shape[2] == 1 else image)
        return self._match_views(left8, signed_sum_uint8(np.asarray(voxel, np.float32)), both)

    def _match_views(
        self, left8: np.ndarray, right8: np.ndarray, both: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(D^l, D^r or None)`` of two ``(H, W)`` uint8 images; ``D^r`` from the mirrored
        pair."""
        d_left = self._match(left8, right8)
        if not both:
            return d_left, None
        mirrored_left = np.ascontiguousarray(right8[:, ::-1])
        mirrored_right = np.ascontiguousarray(left8[:, ::-1])
        d_right = self._match(mirrored_left, mirrored_right)[:, ::-1]
        return d_left, np.ascontiguousarray(d_right)

    def disparity_batch(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """``D^l`` ``(N, 1, H, W)`` float32, NaN invalid, of a collated batch (one frame at a
        time: SGBM, and its reconstructor, see one pair)."""
        out = []
        for i in range(batch["left"].shape[0]):
            sample = {k: v[i : i + 1] for k, v in batch.items() if isinstance(v, torch.Tensor)}
            left = to_gray_uint8(batch["left"][i].permute(1, 2, 0).numpy())
            right = self._right_image(self.front_end.right_of(sample))
            out.append(torch.from_numpy(self._match(left, right)))
        return torch.stack(out)[:, None]

    def disparity(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> np.ndarray:
        """``D^l`` ``(H, W)`` float32, NaN invalid, of one rectified pair (``events`` is the
        right ``(H, W)`` image for ``right == "gray"``).

        Raises:
            ShapeError: the views differ in size.
            EmptyWindowError: no event in the window.
        """
        return self.predict(left, events, t_end_us=t_end_us, window_ms=window_ms, both=False)[0]

    def predict(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        both: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(D^l, D^r)``, each ``(H, W)`` float32, NaN invalid (as
        :meth:`StereoPipeline.predict`); ``D^r`` matches the mirrored pair (None unless
        ``both``)."""
        left8 = to_gray_uint8(np.asarray(left))
        if self.inputs.right == "gray":
            if not isinstance(events, np.ndarray):
                raise ConfigError("SGBM with --right gray takes the right image, not events")
            right = to_gray_uint8(events)
        else:
            if isinstance(events, np.ndarray):
                raise ConfigError(f"SGBM with right input {self.inputs.describe()} takes events")
            if (events.height, events.width) != left8.shape:
                raise ShapeError(
                    f"the left image is {left8.shape[0]}x{left8.shape[1]} but the event sensor "
                    f"is {events.height}x{events.width}; rectify the pair to one size first"
                )
            windows, window_us = event_windows(
                events,
                num_bins=self.inputs.num_bins,
                window_ms=self.inputs.window_ms if window_ms is None else window_ms,
                history=self.inputs.recon_history,
                t_end_us=t_end_us,
            )
            history = windows[None, :-1] if self.inputs.recon_history else None
            image = self.front_end.right_from_voxel(
                windows[-1][None], window_us=window_us, history=history
            )
            right = self._right_image(image)
        if not both:
            return self._match(left8, right), None
        return self._match_views(left8, to_gray_uint8(right), both)

    def __repr__(self) -> str:
        return f"SgbmStereo({self.inputs.describe()}, max_disp_px={self.max_disp_px})"


__all__ = ["LEARNED_RECONS", "SgbmStereo", "default_sgbm_right", "parse_right"]
