"""The user-facing predictor: a right-modality front end and a stereo net, from one model card.

:class:`StereoPipeline` turns a left intensity image and the right sensor's events into
``(D^l, D^r)``. What the right input is comes from the model card of the weights: the
reconstruction net by name (``recon``), the voxel grid fed directly (``voxel``), or the right
gray frame of an intensity-intensity model (``gray``), with the voxel's bins and window length.

Weights are a ``.safetensors`` file with its ``.json`` card beside it (written by
:func:`evstereo.train.export.save_stereo_weights`, loaded by
:func:`evstereo.train.export.load_stereo_weights`). :meth:`StereoPipeline.load` takes a shipped
model's name (``src/evstereo/weights/stereo-<name>.safetensors``), a run folder holding
``model.safetensors`` and ``model.json``, or the path of a ``.safetensors`` file.

Examples:
    >>> pipe = StereoPipeline.load("run/")  # doctest: +SKIP
    >>> d_left, d_right = pipe.predict(left_rgb, right_events)  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import torch

from evstereo.errors import ConfigError, EmptyWindowError, ShapeError, WeightsError

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.recon import Reconstructor
    from evstereo.stereo import StereoNet

DEFAULT_MODEL = "default"
"""The name :meth:`StereoPipeline.load` resolves by default."""

RightKind = Literal["gray", "voxel", "recon"]
_KIND_OF_MODALITY = {"image": "gray", "voxel": "voxel", "recon": "recon"}


def shipped_stereo_path(name: str) -> Path:
    """Where the shipped stereo weights called ``name`` live (they may not)."""
    import evstereo.weights

    return Path(evstereo.weights.__file__).resolve().parent / f"stereo-{name}.safetensors"


def shipped_stereo_names() -> list[str]:
    """Names of the stereo models that ship with this copy of evstereo, sorted (a model's own
    reconstructor, ``stereo-<name>.recon.safetensors``, is not a model)."""
    folder = shipped_stereo_path("x").parent
    paths = folder.glob("stereo-*.safetensors")
    return sorted(p.stem.removeprefix("stereo-") for p in paths if not p.stem.endswith(".recon"))


def right_input_label(right: str, history: int = 0) -> str:
    """``right`` (``gray``, ``voxel``, ``recon:<name>``), with ``+<K> windows`` for a
    reconstruction after ``K`` earlier windows: how reports name a right input."""
    return f"{right}+{history} windows" if history else right


def recon_weights_tag(weights: str | Path | None) -> str:
    """`` (<folder>/<file>)`` naming reconstruction weights that are not the shipped ones (empty
    for those): how reports tell reconstructors of one architecture apart."""
    if weights is None:
        return ""
    path = Path(weights)
    return f" ({path.parent.name}/{path.name})"


@dataclass(frozen=True)
class ModelInputs:
    """What a stereo model was trained on (read from its card).

    Attributes:
        left_channels: 1 (luminance of the left frame) or 3 (RGB).
        right: ``"gray"`` (the right sensor's gray frame), ``"voxel"`` (the voxel grid) or
            ``"recon"`` (an image reconstructed from the voxel grid).
        num_bins: voxel bins ``B``.
        window_ms: event window before the left frame, milliseconds.
        recon: reconstructor name when ``right == "recon"``.
        recon_pretrained: load the shipped reconstruction weights (false: random weights).
        recon_weights: a ``.safetensors`` file of reconstruction weights, or None.
        recon_history: earlier windows (each ``window_ms`` long) the reconstructor steps
            through before the frame's own window; 0: one window from a fresh state.
    """

    left_channels: int = 1
    right: RightKind = "recon"
    num_bins: int = 5
    window_ms: float = 50.0
    recon: str | None = None
    recon_pretrained: bool = True
    recon_weights: str | None = None
    recon_history: int = 0

    @classmethod
    def from_card(
        cls,
        card: Mapping[str, Any],
        where: str = "model card",
        folder: str | Path | None = None,
    ) -> ModelInputs:
        """Read the inputs from a card: its architecture's modalities, and its ``data``
        mapping (the run's data config: ``right_input``, ``num_bins``, ``window_ms``,
        ``recon``, ``recon_pretrained``, ``recon_weights``, ``recon_history``), or an ``inputs``
        mapping with the same keys, which wins. A relative ``recon_weights`` (the model's own
        fine-tuned reconstructor) is taken from ``folder``, the card's folder.

        Raises:
            WeightsError: the card's inputs contradict its architecture.
        """
        arch = card.get("architecture", {})
        left = arch.get("left_modality", {}) or {}
        right = arch.get("right_modality", {}) or {}
        data = card.get("data")
        fields: dict[str, Any] = dict(data) if isinstance(data, Mapping) else {}
        if isinstance(card.get("inputs"), Mapping):
            fields.update(card["inputs"])
        modality_kind = _KIND_OF_MODALITY.get(str(right.get("kind", "recon")), "recon")
        kind = str(fields.get("right_input", modality_kind))
        if kind != modality_kind:
            raise WeightsError(
                f"{where}: the data's right_input '{kind}' does not fit the architecture's "
                f"right modality '{right.get('kind')}'"
            )
        num_bins = int(fields.get("num_bins", right.get("channels", 5) if kind == "voxel" else 5))
        if kind == "voxel" and int(right.get("channels", num_bins)) != num_bins:
            raise WeightsError(
                f"{where}: num_bins {num_bins} differs from the voxel modality's "
                f"{right.get('channels')} channels"
            )
        weights = fields.get("recon_weights")
        if weights is not None and folder is not None:
            weights = Path(folder) / str(weights)  # an absolute path stays as it is
        history = fields.get("recon_history")
        if history is None:  # cards written before the key was recorded in "data"
            trained = (card.get("train_config") or {}).get("data") or {}
            history = trained.get("recon_history", 0) if isinstance(trained, Mapping) else 0
        history = int(history or 0)
        if history < 0 or (history and kind != "recon"):
            raise WeightsError(
                f"{where}: recon_history {history} needs a 'recon' right input and must be >= 0"
            )
        return cls(
            left_channels=int(left.get("channels", 1)),
            right=kind,  # type: ignore[arg-type]
            num_bins=num_bins,
            window_ms=float(fields.get("window_ms", 50.0)),
            recon=str(fields.get("recon", "firenet")) if kind == "recon" else None,
            recon_pretrained=bool(fields.get("recon_pretrained", True)),
            recon_weights=None if weights is None else str(weights),
            recon_history=history,
        )

    def describe(self) -> str:
        """A short label of the right input: ``gray``, ``voxel``, ``recon:<name>`` (with
        :func:`recon_weights_tag` for weights that are not the shipped ones) or, with history,
        ``recon:<name>+<K> windows``."""
        if self.right != "recon":
            return self.right
        label = f"recon:{self.recon}{recon_weights_tag(self.recon_weights)}"
        return right_input_label(label, self.recon_history)


def resolve_weights(name_or_path: str | Path) -> Path:
    """The ``.safetensors`` file of a shipped model name, a run folder or a weights path.

    Raises:
        WeightsError: no shipped model of that name, a folder without ``model.safetensors``,
            or a path that does not exist.
    """
    from evstereo.train.export import WEIGHTS_NAME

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


def _left_tensor(left: np.ndarray, channels: int) -> torch.Tensor:
    """``(H, W)`` or ``(H, W, 3)`` uint8/float image -> ``(1, channels, H, W)`` float32 [0, 1]."""
    from evstereo.train.data import to_gray

    image = np.asarray(left)
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise ShapeError(f"left must be an (H, W) or (H, W, 3) image, got shape {image.shape}")
    if image.dtype == np.uint8:
        values = image.astype(np.float32) / 255.0
    elif image.dtype == np.uint16:
        values = image.astype(np.float32) / 65535.0
    elif image.dtype.kind == "f":
        values = np.clip(image.astype(np.float32), 0.0, 1.0)
        if not np.all(np.isfinite(values)):
            raise ShapeError("left holds NaN or infinite values")
    else:
        raise ShapeError(f"left must be uint8, uint16 or float in [0, 1], got {image.dtype}")
    tensor = torch.from_numpy(np.ascontiguousarray(values))
    tensor = tensor[None] if tensor.ndim == 2 else tensor.permute(2, 0, 1)  # (C, H, W)
    if channels == 1 and tensor.shape[0] == 3:
        tensor = to_gray(tensor)
    elif channels == 3 and tensor.shape[0] == 1:
        tensor = tensor.expand(3, -1, -1)
    return tensor[None].contiguous()


class StereoPipeline:
    """A stereo net and the right-modality front end it was trained with.

    Args:
        net: the stereo net.
        inputs: what it takes (:class:`ModelInputs`).
        device: where it runs.
        reconstructor: the front end for ``inputs.right == "recon"`` (built from ``inputs``
            when None).
        card: the model card, kept for reports.
        source: where the weights came from.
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
    ) -> None:
        self.device = torch.device(device)
        self.net = net.to(self.device).eval()
        self.inputs = inputs
        self.card = dict(card or {})
        self.source = source
        self.reconstructor = reconstructor
        if inputs.right == "recon" and reconstructor is None:
            from evstereo.recon import build

            self.reconstructor = build(
                inputs.recon or "firenet",
                pretrained=inputs.recon_pretrained,
                device=self.device,
                weights=inputs.recon_weights,
            )

    @classmethod
    def load(
        cls, name_or_path: str | Path = DEFAULT_MODEL, *, device: str | torch.device = "cpu"
    ) -> StereoPipeline:
        """Load a shipped model by name, a run folder, or a ``.safetensors`` file.

        Raises:
            WeightsError: no such model (for ``"default"``: none ships yet), missing or
                corrupt files, a card that does not fit its tensors, or missing
                reconstruction weights.
        """
        from evstereo.train.export import card_path, load_stereo_weights, read_card

        path = resolve_weights(name_or_path)
        card = read_card(path)
        inputs = ModelInputs.from_card(card, where=str(card_path(path)), folder=Path(path).parent)
        net = load_stereo_weights(path)
        return cls(net, inputs, device=device, card=card, source=str(name_or_path))

    # -- properties ------------------------------------------------------------------------------
    @property
    def max_disp_px(self) -> int:
        """The net's disparity range, pixels."""
        return int(self.net.config.max_disp_px)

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
        """The net's right input from voxel grids.

        Args:
            voxel: ``(N, B, H, W)`` float32 normalised voxel grids.
            window_us: their window length (for the filter reconstructor).
            history: ``(N, K, B, H, W)`` the ``inputs.recon_history`` windows before each
                voxel's, oldest first (required when the model was trained with history).

        Returns:
            ``(N, C_r, H, W)`` on the pipeline's device: the voxel itself, or the
            reconstructed ``(N, 1, H, W)`` image (from a fresh state after the history
            windows, as in training).

        Raises:
            ConfigError: the model takes the right gray frame, not events, or the history
                windows are missing or of another count.
        """
        if self.inputs.right == "gray":
            raise ConfigError(
                "this model was trained on the right sensor's gray frame (intensity-intensity): "
                "give it the right image, not events"
            )
        voxel = voxel.to(self.device, torch.float32)
        if voxel.ndim != 4 or voxel.shape[1] != self.inputs.num_bins:
            raise ShapeError(
                f"voxel must be (N, {self.inputs.num_bins}, H, W), got {tuple(voxel.shape)}"
            )
        if self.inputs.right == "voxel":
            return voxel
        assert self.reconstructor is not None
        duration = float(window_us if window_us is not None else self.inputs.window_ms * 1e3)
        k = self.inputs.recon_history
        if k and (history is None or history.ndim != 5 or history.shape[1] != k):
            got = "none" if history is None else f"shape {tuple(history.shape)}"
            raise ConfigError(
                f"this model reconstructs after {k} earlier event windows: give them as "
                f"history (N, {k}, B, H, W), got {got} (for a data set: history_windows={k})"
            )
        windows = voxel[:, None]
        if k:
            windows = torch.cat([history.to(self.device, torch.float32), windows], dim=1)
        image = self.reconstructor.run_windows(windows, duration_us=duration)
        return image.to(self.device, torch.float32)

    def voxel_of(
        self, events: Events, *, t_end_us: int | None = None, window_ms: float | None = None
    ) -> tuple[torch.Tensor, float]:
        """The ``(B, H, W)`` float32 voxel grid of the window ``[t_end - window, t_end)`` and
        the window length in microseconds.

        Raises:
            EmptyWindowError: no event in the window.
        """
        windows, window_us = self.windows_of(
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
        """The ``(K + 1, B, H, W)`` float32 voxel grids of the window ``[t_end - window,
        t_end)`` and of the ``K`` windows of the same length before it (oldest first; empty
        ones are zeros), with the window length in microseconds. ``K`` is ``history``,
        by default the model's ``inputs.recon_history``.

        Raises:
            EmptyWindowError: no event in the last window.
        """
        from evstereo.events import voxel_windows

        window_us = round(
            float(window_ms if window_ms is not None else self.inputs.window_ms) * 1e3
        )
        if window_us <= 0:
            raise ConfigError(f"window_ms must be > 0, got {window_ms}")
        if t_end_us is None:
            if len(events) == 0:
                raise EmptyWindowError("the event stream is empty; there is nothing to match")
            t_end_us = int(events.t[-1]) + 1
        t_end = int(t_end_us)
        window = events.window(t_end - window_us, t_end)
        if len(window) == 0:
            raise EmptyWindowError(
                f"no events in the window [{t_end - window_us}, {t_end}) us; the stream spans "
                f"[{int(events.t[0]) if len(events) else 0}, "
                f"{int(events.t[-1]) if len(events) else 0}] us (set --t-end-us / --window-ms)"
            )
        count = self.inputs.recon_history if history is None else int(history)
        grids = voxel_windows(events, t_end, window_us, count + 1, self.inputs.num_bins)
        return torch.from_numpy(grids), float(window_us)

    # -- prediction ------------------------------------------------------------------------------
    def prepare_batch(self, batch: Mapping[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
        """The net's ``(left, right)`` inputs from a collated :class:`SyntheticStereo` batch
        (``left`` ``(N, 3, H, W)`` RGB and ``right_voxel`` or ``right_gray``, with
        ``right_voxel_history`` for a model trained with ``recon_history``)."""
        from evstereo.data.synthetic import HISTORY_KEY
        from evstereo.train.data import to_gray

        left = batch["left"].to(self.device, torch.float32)
        if self.inputs.left_channels == 1:
            left = to_gray(left)
        if self.inputs.right == "gray":
            if "right_gray" not in batch:
                raise ConfigError("this model takes the right gray frame; the batch has none")
            return left, batch["right_gray"].to(self.device, torch.float32)
        return left, self.right_from_voxel(batch["right_voxel"], history=batch.get(HISTORY_KEY))

    def predict_batch(
        self, left: torch.Tensor, right: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(D^l, D^r)``, each ``(N, 1, H, W)`` float32 pixels >= 0, of prepared inputs.

        Args:
            left: ``(N, C_l, H, W)`` float32 left images in [0, 1].
            right: ``(N, C_r, H, W)`` the right modality (see :meth:`prepare_batch`).
        """
        with torch.no_grad():
            d_left, d_right = self.net.predict_both(
                left.to(self.device, torch.float32), right.to(self.device, torch.float32)
            )
        return d_left.clamp_min(0.0), d_right.clamp_min(0.0)

    def predict(
        self,
        left: np.ndarray,
        events: Events | np.ndarray,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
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

        Returns:
            ``(disparity_left, disparity_right)``, each ``(H, W)`` float32 pixels >= 0.

        Raises:
            ShapeError: the image and the event sensor differ in size (rectify first).
            EmptyWindowError: no event in the window.
        """
        image = np.asarray(left)
        if image.ndim not in (2, 3):
            raise ShapeError(f"left must be (H, W) or (H, W, 3), got shape {image.shape}")
        H, W = image.shape[:2]
        left_t = _left_tensor(image, self.inputs.left_channels)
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
            right_t = _left_tensor(events, 1)
        else:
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
            windows, window_us = self.windows_of(events, t_end_us=t_end_us, window_ms=window_ms)
            right_t = self.right_from_voxel(
                windows[-1][None],
                window_us=window_us,
                history=windows[None, :-1] if self.inputs.recon_history else None,
            )
        d_left, d_right = self.predict_batch(left_t, right_t)
        return (
            d_left[0, 0].cpu().numpy().astype(np.float32),
            d_right[0, 0].cpu().numpy().astype(np.float32),
        )

    def __repr__(self) -> str:
        return f"StereoPipeline({self.describe()}, source={self.source!r})"
