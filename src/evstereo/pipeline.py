"""The user-facing predictor: a right-input front end and a stereo net, from one model card.

:class:`StereoPipeline` turns a left intensity image and the right sensor's events into
``(D^l, D^r)``. What the right input is comes from the model card of the weights
(:class:`~evstereo.inputs.ModelInputs`): the reconstruction net by name (``recon``), the voxel
grid fed directly (``voxel``), or the right gray frame of an intensity-intensity model
(``gray``), with the voxel's bins and window length; :class:`~evstereo.inputs.RightInput`
turns the events into the net's right tensor.

Weights are a ``.safetensors`` file with its ``.json`` card beside it (written by
:func:`evstereo.stereo.weights.save_stereo_weights`, loaded by
:func:`evstereo.stereo.weights.load_stereo_weights`). :meth:`StereoPipeline.load` takes a
shipped model's name (``src/evstereo/weights/stereo-<name>.safetensors``), a run folder holding
``model.safetensors`` and ``model.json``, or the path of a ``.safetensors`` file.

A pipeline is a matcher (:class:`evstereo.eval.Matcher`): :meth:`StereoPipeline.disparity_batch`
and :meth:`StereoPipeline.disparity` give the left-view disparity alone.

Examples:
    >>> pipe = StereoPipeline.load("run/")  # doctest: +SKIP
    >>> d_left, d_right = pipe.predict(left_rgb, right_events)  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

import evstereo.weights
from evstereo.errors import ConfigError, ShapeError, WeightsError
from evstereo.inputs import (
    ModelInputs,
    RightInput,
    image_tensor,
    recon_weights_tag,
    right_input_label,
)
from evstereo.recon.base import PRECISIONS
from evstereo.stereo.guidance import Guidance
from evstereo.stereo.weights import WEIGHTS_NAME, card_path, load_stereo_weights, read_card

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.recon import Reconstructor
    from evstereo.stereo import StereoNet

DEFAULT_MODEL = "default"
"""The name :meth:`StereoPipeline.load` resolves by default."""


def shipped_stereo_path(name: str) -> Path:
    """Where the shipped stereo weights called ``name`` live (they may not)."""
    return Path(evstereo.weights.__file__).resolve().parent / f"stereo-{name}.safetensors"


def shipped_stereo_names() -> list[str]:
    """Names of the stereo models that ship with this copy of evstereo, sorted (a model's own
    reconstructor, ``stereo-<name>.recon.safetensors``, is not a model)."""
    folder = shipped_stereo_path("x").parent
    paths = folder.glob("stereo-*.safetensors")
    return sorted(p.stem.removeprefix("stereo-") for p in paths if not p.stem.endswith(".recon"))


def resolve_weights(name_or_path: str | Path) -> Path:
    """The ``.safetensors`` file of a shipped model name, a run folder or a weights path.

    Raises:
        WeightsError: no shipped model of that name, a folder without ``model.safetensors``,
            or a path that does not exist.
    """
    text = str(name_or_path)
    path = Path(text)
    looks_like_path = (
        isinstance(name_or_path, Path)
        or "/" in text
        or "\\" in text
        or path.suffix in (".safetensors", ".json")
        or path.exists()
    )
    if not looks_like_path:
        shipped = shipped_stereo_path(text)
        if not shipped.is_file():
            known = shipped_stereo_names()
            raise WeightsError(
                f"no stereo model named '{text}' is shipped; train one with `evstereo train "
                f"...` and pass its run folder (shipped models: {known or 'none'})"
            )
        return shipped
    if path.is_dir():
        weights = path / WEIGHTS_NAME
        if not weights.is_file():
            hint = (
                " (it holds a checkpoint.pt: the run has not finished)"
                if (path / "checkpoint.pt").is_file()
                else ""
            )
            raise WeightsError(f"the folder {path} has no {WEIGHTS_NAME}{hint}")
        return weights
    if path.suffix == ".json":
        path = path.with_suffix(".safetensors")
    if not path.is_file():
        raise WeightsError(f"no stereo weights at {path}")
    return path


class StereoPipeline:
    """A stereo net and the right-input front end it was trained with.

    Args:
        net: the stereo net.
        inputs: what it takes (:class:`ModelInputs`).
        device: where it runs.
        reconstructor: the front end's reconstructor for ``inputs.right == "recon"`` (built
            from ``inputs`` when None).
        card: the model card, kept for reports.
        source: where the weights came from.
        precision: ``"float32"`` (the default) or ``"bfloat16"``: the net's forward passes run
            under bfloat16 autocast (convolutions and correlations in bfloat16, the disparity
            returned in float32) and a reconstructor built here runs in bfloat16 too. Faster
            on CPUs with AVX-512 BF16 or AMX, slower elsewhere; predictions differ from
            float32 ones by a fraction of a pixel (``benchmarks/bench_recording.py`` measures
            both).

    Raises:
        ConfigError: an unknown ``precision``.
    """

    def __init__(
        self,
        net: StereoNet,
        inputs: ModelInputs,
        *,
        device: str | torch.device = "cpu",
        reconstructor: Reconstructor | None = None,
        card: Mapping[str, Any] | None = None,
        source: str | None = None,
        precision: str = "float32",
    ) -> None:
        if precision not in PRECISIONS:
            raise ConfigError(f"unknown precision {precision!r}; known: {', '.join(PRECISIONS)}")
        self.device = torch.device(device)
        self.net = net.to(self.device).eval()
        self.inputs = inputs
        self.card = dict(card or {})
        self.source = source
        self.precision = precision
        self.front_end = RightInput(
            inputs, device=self.device, reconstructor=reconstructor, precision=precision
        )

    @classmethod
    def load(
        cls,
        name_or_path: str | Path = DEFAULT_MODEL,
        *,
        device: str | torch.device = "cpu",
        precision: str = "float32",
    ) -> StereoPipeline:
        """Load a shipped model by name, a run folder, or a ``.safetensors`` file, to run in
        ``precision`` (see the class).

        Raises:
            WeightsError: no such model (for ``"default"``: none ships yet), missing or
                corrupt files, a card that does not fit its tensors, or missing
                reconstruction weights.
            ConfigError: an unknown ``precision``.
        """
        path = resolve_weights(name_or_path)
        card = read_card(path)
        inputs = ModelInputs.from_card(card, where=str(card_path(path)), folder=Path(path).parent)
        net = load_stereo_weights(path)
        return cls(
            net, inputs, device=device, card=card, source=str(name_or_path), precision=precision
        )

    def _autocast(self) -> contextlib.AbstractContextManager:
        """The context of a forward pass: bfloat16 autocast, or nothing for float32."""
        if self.precision == "float32":
            return contextlib.nullcontext()
        return torch.autocast(self.device.type, dtype=PRECISIONS[self.precision])

    # -- properties ------------------------------------------------------------------------------
    @property
    def reconstructor(self) -> Reconstructor | None:
        """The front end's reconstructor (None unless the right input is ``recon``)."""
        return self.front_end.reconstructor

    @property
    def max_disp_px(self) -> int:
        """The net's disparity range, pixels."""
        return int(self.net.config.max_disp_px)

    @property
    def name(self) -> str:
        """Where the weights came from, or :meth:`describe` (the matcher's name)."""
        return self.source or self.describe()

    def describe(self) -> str:
        """``<net> (<right input>)``, for reports."""
        return f"{self.net.config.name} ({self.inputs.describe()})"

    # -- the front end ---------------------------------------------------------------------------
    def right_from_voxel(
        self,
        voxel: torch.Tensor,
        *,
        window_us: float | None = None,
        history: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The net's ``(N, C_r, H, W)`` right input from ``(N, B, H, W)`` voxel grids (and their
        ``(N, K, B, H, W)`` history): :meth:`evstereo.inputs.RightInput.right_from_voxel`."""
        return self.front_end.right_from_voxel(voxel, window_us=window_us, history=history)

    def voxel_of(
        self, events: Events, *, t_end_us: int | None = None, window_ms: float | None = None
    ) -> tuple[torch.Tensor, float]:
        """The ``(B, H, W)`` float32 voxel grid of the window ``[t_end - window, t_end)`` and
        the window length in microseconds.

        Raises:
            EmptyWindowError: no event in the window.
        """
        windows, window_us = self.front_end.windows_of(
            events, t_end_us=t_end_us, window_ms=window_ms, history=0
        )
        return windows[-1], window_us

    def windows_of(
        self,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        history: int | None = None,
    ) -> tuple[torch.Tensor, float]:
        """The ``(K + 1, B, H, W)`` voxel grids of the window and the ``K`` before it
        (``K`` = ``history``, by default the model's ``recon_history``), with the window length
        in microseconds: :func:`evstereo.inputs.event_windows`.

        Raises:
            EmptyWindowError: no event in the last window.
        """
        return self.front_end.windows_of(
            events, t_end_us=t_end_us, window_ms=window_ms, history=history
        )

    # -- prediction ------------------------------------------------------------------------------
    def prepare_batch(self, batch: Mapping[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
        """The net's ``(left, right)`` inputs from a collated :class:`SyntheticStereo` batch
        (``left`` ``(N, 3, H, W)`` RGB and ``right_voxel`` or ``right_gray``, with
        ``right_voxel_history`` for a model trained with ``recon_history``)."""
        return self.front_end(batch)

    def predict_batch(
        self,
        left: torch.Tensor,
        right: torch.Tensor,
        *,
        guidance: tuple[Guidance, Guidance] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(D^l, D^r)``, each ``(N, 1, H, W)`` float32 pixels >= 0, of prepared inputs.

        Args:
            left: ``(N, C_l, H, W)`` float32 left images in [0, 1].
            right: ``(N, C_r, H, W)`` the right modality (see :meth:`prepare_batch`).
            guidance: the left and right views' sparse hints (:mod:`evstereo.stereo.guidance`).
        """
        if guidance is not None:
            guidance = tuple(g.on(self.device) for g in guidance)
        with torch.no_grad(), self._autocast():
            d_left, d_right = self.net.predict_both(
                left.to(self.device, torch.float32),
                right.to(self.device, torch.float32),
                guidance=guidance,
            )
        return d_left.float().clamp_min(0.0), d_right.float().clamp_min(0.0)

    def left_disparity(
        self, left: torch.Tensor, right: torch.Tensor, *, guidance: Guidance | None = None
    ) -> torch.Tensor:
        """``D^l`` ``(N, 1, H, W)`` float32 pixels >= 0 of prepared inputs (one net pass; the
        same values as :meth:`predict_batch`'s first output), guided by ``guidance``'s hints
        when given."""
        if guidance is not None:
            guidance = guidance.on(self.device)
        with torch.no_grad(), self._autocast():
            d_left = self.net(
                left.to(self.device, torch.float32),
                right.to(self.device, torch.float32),
                guidance=guidance,
            ).disparity
        return d_left.float().clamp_min(0.0)

    def left_guidance(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> Guidance | None:
        """The left view's hints of one pair for :meth:`left_disparity`: None, a plain model
        takes none (:class:`evstereo.eval.guided.GuidedMatcher` gives its own)."""
        del left, events, t_end_us, window_ms
        return None

    def disparity_batch(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """The matcher's batch method: ``D^l`` ``(N, 1, H, W)`` float32 pixels of a collated
        batch (:meth:`prepare_batch`), on the pipeline's device."""
        with torch.no_grad():
            return self.left_disparity(*self.prepare_batch(batch))

    def inputs_of_pair(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        t_end_us: int | None,
        window_ms: float | None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The net's ``(1, C_l, H, W)`` left and ``(1, C_r, H, W)`` right inputs of one pair
        (:meth:`predict`'s arguments; the same errors)."""
        image = np.asarray(left)
        if image.ndim not in (2, 3):
            raise ShapeError(f"left must be (H, W) or (H, W, 3), got shape {image.shape}")
        H, W = image.shape[:2]
        left_t = image_tensor(image, self.inputs.left_channels)
        if self.inputs.right == "gray":
            if not isinstance(events, np.ndarray):
                raise ConfigError(
                    "this model was trained on the right sensor's gray frame (intensity-"
                    "intensity): pass the right (H, W) image instead of events"
                )
            if events.shape[:2] != (H, W):
                raise ShapeError(
                    f"the right image is {events.shape[:2]} but the left is {(H, W)}; "
                    "rectify both to one size first (`evstereo rectify`)"
                )
            return left_t, image_tensor(events, 1)
        if isinstance(events, np.ndarray):
            raise ConfigError(
                f"this model takes events (right input {self.inputs.describe()}), got an array"
            )
        if (events.height, events.width) != (H, W):
            raise ShapeError(
                f"the left image is {H}x{W} but the event sensor is "
                f"{events.height}x{events.width}; rectify the pair to one size first "
                "(`evstereo rectify`)"
            )
        right_t = self.front_end.right_of_events(events, t_end_us=t_end_us, window_ms=window_ms)
        return left_t, right_t

    def predict(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        guidance: tuple[Guidance, Guidance] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Disparity of one rectified pair.

        Args:
            left: ``(H, W, 3)`` RGB or ``(H, W)`` gray, uint8 or float in [0, 1].
            events: the right sensor's :class:`~evstereo.events.Events`, of the same
                rectified ``H`` x ``W``; for an intensity-intensity model (card input
                ``gray``) the right ``(H, W)`` gray image instead.
            t_end_us: the window's end (exclusive), microseconds; default just after the last
                event.
            window_ms: the window's length; default the model card's.
            guidance: the left and right views' sparse hints, each ``(1, 1, H, W)``
                (:mod:`evstereo.stereo.guidance`; :mod:`evstereo.eval.guided` makes them).

        Returns:
            ``(disparity_left, disparity_right)``, each ``(H, W)`` float32 pixels >= 0.

        Raises:
            ShapeError: the image and the event sensor differ in size (rectify first).
            EmptyWindowError: no event in the window.
        """
        left_t, right_t = self.inputs_of_pair(left, events, t_end_us, window_ms)
        d_left, d_right = self.predict_batch(left_t, right_t, guidance=guidance)
        return (
            d_left[0, 0].cpu().numpy().astype(np.float32),
            d_right[0, 0].cpu().numpy().astype(np.float32),
        )

    def disparity(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        guidance: Guidance | None = None,
    ) -> np.ndarray:
        """The matcher's one-pair method: ``D^l`` ``(H, W)`` float32 pixels of :meth:`predict`'s
        inputs (``guidance``: the left view's hints), from one net pass."""
        left_t, right_t = self.inputs_of_pair(left, events, t_end_us, window_ms)
        d_left = self.left_disparity(left_t, right_t, guidance=guidance)
        return d_left[0, 0].cpu().numpy().astype(np.float32)

    def __repr__(self) -> str:
        return f"StereoPipeline({self.describe()}, source={self.source!r})"


__all__ = [
    "DEFAULT_MODEL",
    "ModelInputs",
    "StereoPipeline",
    "recon_weights_tag",
    "resolve_weights",
    "right_input_label",
    "shipped_stereo_names",
    "shipped_stereo_path",
]
