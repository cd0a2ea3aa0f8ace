"""Self-supervised adaptation of a trained stereo model to a user's own recording.

:func:`adapt` fine-tunes a model (a shipped name or a run folder, loaded as a
:class:`~evstereo.pipeline.StereoPipeline`) on the user's unlabeled left frame(s) and right
events with the paper's self-supervised objective (:class:`~evstereo.losses.SelfSupervisedLoss`
through :func:`evstereo.train.stereo_steps.self_supervised_step`, the loss config of the source
model's card). Nothing here reads ground truth: a sample is a left image, an event stream and
the instant of the image (:class:`AdaptSample`), and every batch goes through
:func:`~evstereo.train.data.check_no_ground_truth`.

Samples: one left frame gives several training pairs, the event windows that end at the
frame's instant with lengths ``window_scales`` times the model's window (each a different
voxel grid of the same geometry), cut by one random crop per step when ``crop`` is set. The
right input of each window is prepared once through the model's own front end (a frozen
reconstructor, or the voxel grid itself), so a step costs the stereo net's passes only.

Proxy labels (``proxy``): a classical matcher on the same inputs, SGBM of the left image
against the signed voxel sum (``sgbm-voxel``) or of the left log-gradient against the event
count (``edge-sgbm``), gives each training pair a sparse disparity where its own uniqueness,
left-right and speckle checks pass; with ``proxy_agreement_px``, a frame keeps only the pixels
where the matcher's results on all of its windows agree. A smooth-L1 term on those pixels,
weighted by ``proxy_weight``, joins the self-supervised loss (as Tonioni et al., "Unsupervised
adaptation for deep stereo", ICCV 2017, adapt with confident classical matches). It reads no
ground truth either: the matcher sees the left image and the events only. The defaults
(``sgbm-voxel``, weight 0.3, agreement within 1 px) are the choice of
``scripts/tune_adaptation.py`` on its validation protocol.

BatchNorm layers keep their trained statistics (evaluation mode) while the weights move: a
few frames of one scene would otherwise replace the statistics of the whole training set.

:func:`save_adapted` writes a run folder (``model.safetensors`` and a ``model.json`` card that
names the source model and the adaptation; a model's own reconstructor is copied beside it),
which ``evstereo predict --model RUN`` loads.

Examples:
    >>> samples = [AdaptSample(left=image, events=events, t_end_us=300_000)]  # doctest: +SKIP
    >>> result = adapt("default", samples, AdaptConfig(minutes=2))  # doctest: +SKIP
    >>> save_adapted(result, "runs/my-rig")  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
import torch
from torch import nn

from evstereo.config import from_dict, to_dict
from evstereo.errors import ConfigError, EmptyWindowError, ShapeError, TrainingError
from evstereo.eval.agreement import agreeing_labels
from evstereo.events.container import Events
from evstereo.fileio import write_bytes_atomic, write_text_atomic
from evstereo.inputs import image_tensor
from evstereo.losses import LossConfig, SelfSupervisedLoss
from evstereo.losses.supervised import supervised_loss
from evstereo.modelcard import card_path, read_card
from evstereo.pipeline import StereoPipeline, resolve_weights
from evstereo.runs.checkpoint import git_revision
from evstereo.runs.logging import TrainProgress
from evstereo.train.export import WEIGHTS_NAME, own_recon_weights, save_stereo_weights
from evstereo.train.stereo_steps import StereoCaller, self_supervised_step

Losses = Literal["all", "gd+sm"]
Proxy = Literal["none", "sgbm-voxel", "edge-sgbm"]
PROXIES: tuple[str, ...] = get_args(Proxy)
"""The proxy-label sources :class:`AdaptConfig` takes (``none``: the paper's losses alone)."""


@dataclass(frozen=True)
class AdaptConfig:
    """How long and how an adaptation runs.

    Attributes:
        steps: the most optimizer steps.
        minutes: a time budget, counted from the call (input preparation included); the run
            stops before a step that, as long as the mean step so far, would pass it (None:
            none).
        lr: Adam's learning rate.
        batch_size: training pairs per step.
        crop: ``(height, width)`` random crop of each step (one region for the whole batch),
            or None for full frames.
        window_scales: lengths of the event windows ending at each frame, as multiples of
            the model's window.
        losses: ``all`` (the source card's four terms at their full weights) or ``gd+sm``
            (``L_cc`` and ``L_itn`` off: 2 net passes a step instead of 6).
        seed: the crops' and the batches' generator.
        threads: torch threads during the run (None: unchanged).
        proxy: the classical matcher whose confident matches become sparse labels
            (:data:`PROXIES`; ``none``: no proxy term, the paper's losses alone).
        proxy_weight: the weight of the proxy term beside the self-supervised total.
        proxy_agreement_px: None (each window keeps its own labels), or keep a frame's
            labels only where the matcher's results on all of its windows lie within this many
            pixels of each other (their median), for every window of the frame.
        proxy_net_agreement_px: None, or keep a window's labels only where they lie within
            this many pixels of the starting model's own prediction for that window (two
            independent estimates that agree). Off by default: on the validation protocol
            (``scripts/tune_adaptation.py``) its labels were more accurate but fewer, and the
            adapted error rose.
    """

    steps: int = 400
    minutes: float | None = 10.0
    lr: float = 1e-4
    batch_size: int = 2
    crop: tuple[int, int] | None = None
    window_scales: tuple[float, ...] = (0.6, 0.8, 1.0, 1.2, 1.4)
    losses: Losses = "gd+sm"
    seed: int = 0
    threads: int | None = None
    proxy: Proxy = "sgbm-voxel"
    proxy_weight: float = 0.3
    proxy_agreement_px: float | None = 1.0
    proxy_net_agreement_px: float | None = None

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1:
            raise ConfigError(
                f"steps and batch_size must be >= 1, got {self.steps} and {self.batch_size}"
            )
        if self.minutes is not None and not self.minutes > 0:
            raise ConfigError(f"minutes must be > 0, got {self.minutes}")
        if not self.lr > 0:
            raise ConfigError(f"lr must be > 0, got {self.lr}")
        if not self.window_scales or min(self.window_scales) <= 0:
            raise ConfigError(f"window_scales must be > 0, got {self.window_scales}")
        if self.crop is not None and min(self.crop) < 16:
            raise ConfigError(f"crop must be at least 16x16 pixels, got {self.crop}")
        if self.losses not in ("all", "gd+sm"):
            raise ConfigError(f"losses must be 'all' or 'gd+sm', got {self.losses!r}")
        if self.proxy not in PROXIES:
            raise ConfigError(f"proxy must be one of {list(PROXIES)}, got {self.proxy!r}")
        if not self.proxy_weight >= 0:
            raise ConfigError(f"proxy_weight must be >= 0, got {self.proxy_weight}")
        if self.proxy_agreement_px is not None and not self.proxy_agreement_px >= 0:
            raise ConfigError(
                f"proxy_agreement_px must be >= 0 or None, got {self.proxy_agreement_px}"
            )
        if self.proxy_net_agreement_px is not None and not self.proxy_net_agreement_px >= 0:
            raise ConfigError(
                f"proxy_net_agreement_px must be >= 0 or None, got {self.proxy_net_agreement_px}"
            )


@dataclass(frozen=True)
class AdaptSample:
    """One unlabeled frame of the user's recording.

    Attributes:
        left: ``(H, W, 3)`` RGB or ``(H, W)`` gray, uint8 or float in [0, 1], rectified.
        events: the right sensor's events on the same ``H`` x ``W`` grid.
        t_end_us: the frame's instant: the end (exclusive) of its event windows.
    """

    left: np.ndarray
    events: Events
    t_end_us: int


@dataclass(frozen=True)
class AdaptResult:
    """What :func:`adapt` returns.

    Attributes:
        pipeline: the adapted model with the source's front end, in evaluation mode.
        source: the source model's name or path.
        source_card: the source model's card.
        config: the :class:`AdaptConfig` used.
        steps: the steps run; seconds: their wall time.
        first_terms, last_terms: the loss terms (floats) of the first and last step.
        frames, pairs: the left frames given and the training pairs made from them.
    """

    pipeline: StereoPipeline
    source: str
    source_card: dict[str, Any] = field(repr=False)
    config: AdaptConfig
    steps: int
    seconds: float
    first_terms: dict[str, float]
    last_terms: dict[str, float]
    frames: int
    pairs: int


def _freeze_batchnorm(net: nn.Module) -> None:
    for module in net.modules():
        if isinstance(module, nn.modules.batchnorm._BatchNorm):
            module.eval()


@dataclass(frozen=True)
class TrainingPair:
    """One training pair of an adaptation.

    Attributes:
        left: ``(1, C_l, H, W)`` float32 left image.
        right: ``(1, C_r, H, W)`` float32 right input (the model's front end's output).
        proxy: ``(1, 1, H, W)`` float32 proxy disparity, NaN where the matcher found none,
            or None without proxy labels.
    """

    left: torch.Tensor
    right: torch.Tensor
    proxy: torch.Tensor | None = None


def proxy_matcher(proxy: str, max_disp_px: float = 48) -> Any:
    """The classical matcher of a :data:`PROXIES` name (holes left NaN) searching
    ``[0, max_disp_px]``, or None for ``none``.

    Raises:
        ConfigError: an unknown name.
    """
    from evstereo.eval.edge_sgbm import EdgeSgbm
    from evstereo.eval.sgbm_stereo import SgbmStereo

    if proxy == "none":
        return None
    if proxy == "sgbm-voxel":
        return SgbmStereo("voxel", fill=False, max_disp_px=max_disp_px)
    if proxy == "edge-sgbm":
        return EdgeSgbm(fill=False, max_disp_px=max_disp_px)
    raise ConfigError(f"proxy must be one of {list(PROXIES)}, got {proxy!r}")


def labels_near(labels: torch.Tensor, reference: torch.Tensor, tolerance_px: float) -> torch.Tensor:
    """``labels`` kept where they lie within ``tolerance_px`` of ``reference`` (same shape,
    pixels), NaN elsewhere.

    Examples:
        >>> labels = torch.tensor([[1.0, 5.0, float("nan")]])
        >>> labels_near(labels, torch.tensor([[1.5, 2.0, 3.0]]), 1.0).tolist()
        [[1.0, nan, nan]]
    """
    near = (labels - reference).abs() <= tolerance_px  # False where labels are NaN
    return torch.where(near, labels, torch.full_like(labels, float("nan")))


def training_pairs(
    pipe: StereoPipeline,
    samples: Sequence[AdaptSample],
    window_scales: Sequence[float],
    proxy: str = "none",
    agreement_px: float | None = None,
    net_agreement_px: float | None = None,
) -> list[TrainingPair]:
    """The :class:`TrainingPair` of every sample and window length (windows without events
    are skipped), with the ``proxy`` matcher's labels of the same window when asked; with
    ``agreement_px``, every window of a frame gets the frame's :func:`agreeing_labels`; with
    ``net_agreement_px``, a window keeps only the labels within that many pixels of
    ``pipe``'s own prediction for it (:func:`labels_near`).

    Raises:
        ConfigError: no sample gives a non-empty window; an unknown proxy.
        ShapeError: a left image and its events of different sizes.
    """
    matcher = proxy_matcher(proxy, pipe.max_disp_px)  # the net's own range
    pairs = []
    for sample in samples:
        H, W = np.asarray(sample.left).shape[:2]
        if (sample.events.height, sample.events.width) != (H, W):
            raise ShapeError(
                f"a left image is {H}x{W} but its event sensor is {sample.events.height}x"
                f"{sample.events.width}; rectify the pair to one size first (`evstereo rectify`)"
            )
        left = image_tensor(sample.left, pipe.inputs.left_channels).to(pipe.device)
        frame: list[tuple[torch.Tensor, np.ndarray | None]] = []
        for scale in window_scales:
            window_ms = pipe.inputs.window_ms * float(scale)
            try:
                windows, window_us = pipe.windows_of(
                    sample.events, t_end_us=int(sample.t_end_us), window_ms=window_ms
                )
            except EmptyWindowError:
                continue
            history = windows[None, :-1] if pipe.inputs.recon_history else None
            with torch.no_grad():
                right = pipe.right_from_voxel(
                    windows[-1][None], window_us=window_us, history=history
                )
            found = None
            if matcher is not None:
                found = matcher.disparity(
                    np.asarray(sample.left), sample.events,
                    t_end_us=int(sample.t_end_us), window_ms=window_ms,
                )  # fmt: skip
            frame.append((right.to(pipe.device, torch.float32), found))
        if matcher is not None and agreement_px is not None and frame:
            agreed = agreeing_labels([found for _, found in frame], agreement_px)
            frame = [(right, agreed) for right, _ in frame]
        for right, found in frame:
            labels = None
            if found is not None:
                labels = torch.from_numpy(np.asarray(found, np.float32))[None, None]
                labels = labels.to(pipe.device)
                if net_agreement_px is not None:
                    own = pipe.left_disparity(left, right)
                    labels = labels_near(labels, own, net_agreement_px)
            pairs.append(TrainingPair(left, right, labels))
    if not pairs:
        raise ConfigError(
            "no training pair: every event window before the given instants is empty "
            "(check --t-end-us against the events' time span)"
        )
    return pairs


def proxy_loss(disparity: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """Smooth L1 (1 px) of ``disparity`` ``(N, 1, H, W)`` against ``labels`` of the same
    shape over their finite pixels (0 when there are none).

    Examples:
        >>> labels = torch.tensor([[[[1.0, float("nan"), 3.0]]]])
        >>> proxy_loss(torch.tensor([[[[1.0, 9.0, 5.0]]]]), labels).item()
        0.75
    """
    valid = torch.isfinite(labels)
    if not bool(valid.any()):
        return disparity.new_zeros(())
    return supervised_loss(disparity, labels, valid)


def _loss_config(card: dict[str, Any], losses: Losses) -> LossConfig:
    trained = (card.get("train_config") or {}).get("loss")
    config = from_dict(LossConfig, trained, where="model card loss") if trained else LossConfig()
    config = dataclasses.replace(config, ramp_start_step=0, ramp_steps=0)
    if losses == "gd+sm":
        config = dataclasses.replace(config, weight_cc=0.0, weight_itn=0.0)
    return config


def _batch(
    pairs: list[TrainingPair],
    rng: np.random.Generator,
    batch_size: int,
    crop: tuple[int, int] | None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    chosen = rng.choice(len(pairs), size=batch_size, replace=len(pairs) < batch_size)
    left = torch.cat([pairs[i].left for i in chosen])
    right = torch.cat([pairs[i].right for i in chosen])
    labels = None
    if all(pairs[i].proxy is not None for i in chosen):
        labels = torch.cat([pairs[i].proxy for i in chosen])  # type: ignore[misc]
    if crop is not None:
        H, W = left.shape[-2:]
        ch, cw = min(crop[0], H), min(crop[1], W)
        y, x = int(rng.integers(0, H - ch + 1)), int(rng.integers(0, W - cw + 1))
        left, right = left[..., y : y + ch, x : x + cw], right[..., y : y + ch, x : x + cw]
        if labels is not None:
            labels = labels[..., y : y + ch, x : x + cw]
    return left.contiguous(), right.contiguous(), labels


def adapt(
    model: str | Path | StereoPipeline,
    samples: Sequence[AdaptSample],
    config: AdaptConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    progress: bool = True,
) -> AdaptResult:
    """Fine-tune ``model`` on ``samples`` with the self-supervised losses (no ground truth).

    Args:
        model: a shipped model's name, a run folder or weights path, or a loaded pipeline
            (its net is copied; the original is left as it was).
        samples: the user's frames (:class:`AdaptSample`).
        config: steps, time budget, learning rate... (:class:`AdaptConfig`).
        device: where it runs.
        progress: show a progress bar (on a terminal).

    Returns:
        An :class:`AdaptResult` holding the adapted pipeline.

    Raises:
        ConfigError: no samples, or none with events before its instant; a model that takes
            the right gray frame (intensity-intensity), which has no events to adapt to.
        TrainingError: a non-finite loss.
        WeightsError: an unknown model.
    """
    import copy

    start = time.perf_counter()
    config = config or AdaptConfig()
    if not samples:
        raise ConfigError("adaptation needs at least one left frame with its events")
    source = (
        model if isinstance(model, StereoPipeline) else StereoPipeline.load(model, device=device)
    )
    if source.inputs.right == "gray":
        raise ConfigError(
            "this model takes the right gray frame (intensity-intensity); adaptation needs a "
            "model that takes events"
        )
    threads = torch.get_num_threads()
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    try:
        net = copy.deepcopy(source.net).to(source.device)
        pipe = StereoPipeline(
            net,
            source.inputs,
            device=source.device,
            reconstructor=source.reconstructor,
            card=source.card,
            source=source.source,
        )
        pairs = training_pairs(
            pipe, samples, config.window_scales, config.proxy, config.proxy_agreement_px,
            config.proxy_net_agreement_px,
        )  # fmt: skip
        loss = SelfSupervisedLoss(_loss_config(source.card, config.losses))
        caller = StereoCaller(net)
        optimizer = torch.optim.Adam(net.parameters(), lr=config.lr)
        rng = np.random.default_rng(config.seed)
        torch.manual_seed(config.seed)
        captured: dict[str, torch.Tensor] = {}
        left_kind = net.config.left_modality.kind
        right_kind = net.config.right_modality.kind
        budget_s = None if config.minutes is None else 60.0 * config.minutes
        first: dict[str, float] = {}
        last: dict[str, float] = {}
        steps = 0
        net.train()
        _freeze_batchnorm(net)
        with TrainProgress(config.steps, 0, description="adapting", enabled=progress) as bar:
            for step in range(config.steps):
                left, right, labels = _batch(pairs, rng, config.batch_size, config.crop)
                batch = {"left": left, "right_voxel": right}
                terms = self_supervised_step(
                    caller, left, right, batch, loss, step=step,
                    left_kind=left_kind, right_kind=right_kind,
                    capture=captured,
                )  # fmt: skip
                if labels is not None:
                    terms["proxy"] = proxy_loss(captured["disparity_left"], labels)
                    terms["total"] = terms["total"] + config.proxy_weight * terms["proxy"]
                total = terms["total"]
                if not bool(torch.isfinite(total.detach())):
                    raise TrainingError(f"non-finite adaptation loss at step {step + 1}")
                optimizer.zero_grad(set_to_none=True)
                total.backward()
                torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
                optimizer.step()
                last = {k: float(v.detach()) for k, v in terms.items()}
                first = first or dict(last)
                steps = step + 1
                bar.advance(last["total"])
                elapsed = time.perf_counter() - start
                if budget_s is not None and elapsed + elapsed / steps > budget_s:
                    break  # the next step (as long as the mean so far) would pass the budget
        net.eval()
    finally:
        torch.set_num_threads(threads)
    return AdaptResult(
        pipeline=pipe,
        source=str(source.source),
        source_card=dict(source.card),
        config=config,
        steps=steps,
        seconds=time.perf_counter() - start,
        first_terms=first,
        last_terms=last,
        frames=len(samples),
        pairs=len(pairs),
    )


def save_adapted(result: AdaptResult, out_dir: str | Path, *, command: str = "") -> Path:
    """Write the adapted model as a run folder ``out_dir`` (``model.safetensors``,
    ``model.json``; the source's own reconstructor, if it has one, as ``recon.safetensors``).

    Returns:
        The weights path.
    """

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    card = result.source_card
    data = dict(card.get("data") or {})
    source_file = card.get("weights_file")
    own_recon = None
    if data.get("recon_weights"):
        own_recon = own_recon_weights(card, resolve_weights(result.source).parent)
    if own_recon is not None:
        target = out / "recon.safetensors"
        write_bytes_atomic(target, own_recon.read_bytes())
        recon_card = {**read_card(own_recon), "weights_file": target.name}
        write_text_atomic(card_path(target), json.dumps(recon_card, indent=2) + "\n")
        data["recon_weights"] = target.name
    cfg = result.config
    new_card = {
        "name": f"{card.get('name', result.source)}-adapted",
        "command": command,
        "mode": "self_supervised_adaptation",
        "data": data,
        "seed": cfg.seed,
        "steps": result.steps,
        "metrics": {"adapt_first_step": result.first_terms, "adapt_last_step": result.last_terms},
        "adapted_from": {
            "model": result.source,
            "weights_file": source_file,
            "sha256": card.get("sha256"),
            "name": card.get("name"),
        },
        "adaptation": {
            **to_dict(cfg),
            "frames": result.frames,
            "pairs": result.pairs,
            "seconds": round(result.seconds, 1),
            "ground_truth": "none read",
        },
        "trained_size": card.get("trained_size") or trained_size(card),
        "train_config": card.get("train_config"),
        "git_revision": git_revision(),
    }
    return save_stereo_weights(result.pipeline.net, out / WEIGHTS_NAME, new_card)


def trained_size(card: dict[str, Any]) -> list[int] | None:
    """``[height, width]`` of the training crops a card records (``data.crop``), or None."""
    crop = (card.get("data") or {}).get("crop")
    return None if crop is None else [int(v) for v in crop]


__all__ = [
    "AdaptConfig",
    "AdaptResult",
    "AdaptSample",
    "PROXIES",
    "TrainingPair",
    "adapt",
    "agreeing_labels",
    "case_adapter",
    "labels_near",
    "proxy_loss",
    "proxy_matcher",
    "save_adapted",
    "training_pairs",
]


def case_adapter(
    model: str | Path, config: AdaptConfig, *, device: str | torch.device = "cpu"
) -> Any:
    """A function from a benchmark case (:class:`~evstereo.eval.real_cases.RealCase`) to the
    :class:`AdaptResult` of ``model`` adapted on that case's left image and events only (its
    ground truth is never read), for the real-image benchmark's ``adapted`` row."""
    source = StereoPipeline.load(model, device=device)

    def adapted(case: Any) -> AdaptResult:
        sample = AdaptSample(left=case.left, events=case.events, t_end_us=int(case.t_end_us))
        return adapt(source, [sample], config, progress=False)

    return adapted
