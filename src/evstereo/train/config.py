"""The typed, frozen config of a training run (``configs/train/*.yaml``).

A :class:`TrainConfig` fully describes a run: the data and which right-view input the net sees,
the architecture (or where to take it from), the starting weights, the mode (supervised
pre-training or self-supervised fine-tuning), the losses, the optimizer and its schedule, and
the run's bookkeeping. The resolved config (with the architecture filled in) is saved beside the
run as ``config.yaml`` and inside every checkpoint.

Examples:
    >>> data = {"train_dir": "data/synth-target-train", "right_input": "recon"}
    >>> cfg = from_dict(TrainConfig, {"data": data, "model": "aanet-cpu"})
    >>> cfg.mode, cfg.optimizer.lr, cfg.model.right_modality
    ('supervised', 0.0001, Modality(kind='recon', channels=1))
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from evstereo.config import from_dict, load_config, to_dict
from evstereo.errors import ConfigError
from evstereo.inputs import RightInputKind, check_right_input, right_modality
from evstereo.losses import LossConfig
from evstereo.recon import learned_reconstructors
from evstereo.stereo import StereoConfig, config_from_name


@dataclass(frozen=True)
class DataConfig:
    """Where the samples come from and how they are cut.

    Attributes:
        train_dir: a folder written by ``evstereo simulate`` (``index.json``, ``seq_*.h5``);
            ``None`` with ``generator`` alone.
        generator: ``"natural"`` draws a new pair for every training sample instead
            (:mod:`evstereo.sim.natural_pairs`), at the ``crop`` size: the right gray image
            (``right_input: gray``), or the events of that image moving along a random motion
            ending at its pose (``voxel``, ``recon``).
        generator_fraction: with both ``train_dir`` and ``generator``, the share of samples
            drawn by the generator (each sample's source is drawn from its seed); the rest
            come from the folder.
        generator_val_samples: with ``generator`` and no ``val_dir``, evaluate on this many
            pairs of the generator drawn from seeds of their own (a validation split); 0 for
            no evaluation.
        val_dir: a folder with ground truth for the periodic evaluation (EPE, bad-pixel rates),
            or ``None`` for no evaluation.
        right_input: what the net's right input is: ``"gray"`` (the right sensor's sharp gray
            frame: intensity-intensity pre-training and the upper bound; ground truth only),
            ``"voxel"`` (the event voxel grid itself) or ``"recon"`` (an image reconstructed
            from the voxel by :func:`evstereo.recon.build`).
        left_frame: ``"sharp"`` or ``"blurred"`` (exposure-blurred) left frame.
        recon: reconstructor name for ``right_input == "recon"`` (``e2vid``, ``firenet``,
            ``filter``).
        recon_pretrained: load the shipped reconstruction weights (a ``WeightsError`` when
            none ship); false starts from random weights (for tests and timing only).
        recon_weights: a ``.safetensors`` file to load instead of the shipped weights.
        recon_trainable: fine-tune the learned reconstructor together with the stereo net
            (end to end through the run's losses, at ``optimizer.recon_lr``); its weights are
            saved beside the stereo net's and named in the card, so evaluation and prediction
            use them. False keeps it frozen.
        num_bins: voxel grid bins ``B``.
        window_ms: event window before each left frame, milliseconds.
        recon_history: with ``right_input == "recon"``, the number of earlier windows (each
            ``window_ms`` long, just before the frame's own) that the recurrent reconstructor
            steps through from its initial state before the frame's window; 0 reconstructs
            every frame from a fresh state on its own window alone.
        loss_recon: a reconstructor (``firenet``, ``e2vid``; its shipped weights, frozen)
            whose image of the right events stands in for the net's right input in the terms
            that compare images (L_gd and L_sm) of a self-supervised run on the voxel grid; the
            net still reads the voxel grid, and nothing of the reconstructor ships with it.
            ``None``: the terms see the net's own right input.
        loss_recon_history: the earlier windows ``loss_recon`` steps through before the
            frame's own (as ``recon_history``).
        crop: ``(height, width)`` random training crop in pixels, or ``None`` for full frames.
        batch_size: samples per step and process (the global batch is this times the world
            size).
        workers: DataLoader worker processes (0 loads in the main process).
        sequences, frames: subsets of the training folder (see
            :class:`evstereo.data.SyntheticStereo`); all by default.
        val_max_samples: evaluate on the first this many validation samples (``None``: all).
    """

    train_dir: Path | None = None
    val_dir: Path | None = None
    generator: Literal["natural"] | None = None
    generator_fraction: float = 1.0
    generator_val_samples: int = 0
    right_input: RightInputKind = "gray"
    left_frame: Literal["sharp", "blurred"] = "sharp"
    recon: str = "firenet"
    recon_pretrained: bool = True
    recon_weights: Path | None = None
    recon_trainable: bool = False
    num_bins: int = 5
    window_ms: float = 50.0
    recon_history: int = 0
    loss_recon: str | None = None
    loss_recon_history: int = 0
    crop: tuple[int, int] | None = None
    batch_size: int = 4
    workers: int = 0
    sequences: tuple[int, ...] | None = None
    frames: tuple[int, ...] | None = None
    val_max_samples: int | None = None

    def __post_init__(self) -> None:
        check_right_input(self.right_input, "data.right_input")
        if self.train_dir is None and self.generator is None:
            raise ConfigError("give data.train_dir (a folder), data.generator, or both")
        if not 0.0 < self.generator_fraction <= 1.0:
            raise ConfigError(
                f"data.generator_fraction must be in (0, 1], got {self.generator_fraction}"
            )
        if self.generator is not None:
            if self.crop is None:
                raise ConfigError("data.generator draws pairs at data.crop's size: set data.crop")
        if self.generator_val_samples < 0:
            raise ConfigError(
                f"data.generator_val_samples must be >= 0, got {self.generator_val_samples}"
            )
        for name in ("num_bins", "batch_size"):
            if getattr(self, name) < 1:
                raise ConfigError(f"data.{name} must be >= 1, got {getattr(self, name)}")
        if self.workers < 0:
            raise ConfigError(f"data.workers must be >= 0, got {self.workers}")
        if not self.window_ms > 0:
            raise ConfigError(f"data.window_ms must be > 0, got {self.window_ms}")
        if self.recon_history < 0:
            raise ConfigError(f"data.recon_history must be >= 0, got {self.recon_history}")
        if self.recon_history and self.right_input != "recon":
            raise ConfigError(
                f"data.recon_history warms up a reconstructor; it needs data.right_input "
                f"'recon', not {self.right_input!r}"
            )
        if self.recon_trainable and (self.right_input != "recon" or self.recon == "filter"):
            raise ConfigError(
                "data.recon_trainable fine-tunes a learned reconstructor; it needs "
                f"data.right_input 'recon' and a learned data.recon (e2vid, firenet), not "
                f"{self.right_input!r} / {self.recon!r}"
            )
        learned = learned_reconstructors()
        if self.loss_recon is not None and (
            self.right_input != "voxel" or self.loss_recon not in learned
        ):
            raise ConfigError(
                "data.loss_recon shows the losses a learned reconstruction of the voxel grid "
                f"the net reads: it needs data.right_input 'voxel' and one of "
                f"{list(learned)}, not {self.right_input!r} / {self.loss_recon!r}"
            )
        if self.loss_recon_history < 0 or (self.loss_recon_history and self.loss_recon is None):
            raise ConfigError(
                f"data.loss_recon_history must be >= 0 and needs data.loss_recon, got "
                f"{self.loss_recon_history} with loss_recon {self.loss_recon!r}"
            )
        if self.crop is not None and min(self.crop) < 1:
            raise ConfigError(f"data.crop must be positive (height, width), got {self.crop}")
        if self.val_max_samples is not None and self.val_max_samples < 1:
            raise ConfigError(f"data.val_max_samples must be >= 1, got {self.val_max_samples}")

    @property
    def history_windows(self) -> int:
        """The earlier event windows each sample carries: for the net's reconstructor
        (``recon_history``) or the losses' (``loss_recon_history``)."""
        return max(self.recon_history, self.loss_recon_history)


@dataclass(frozen=True)
class InitConfig:
    """Weights to start a fresh run from (a resumed run ignores them).

    Attributes:
        path: a training checkpoint (``checkpoint.pt``) or exported weights
            (``model.safetensors`` with its ``model.json`` card beside it).
        split_features: the source net is ``shared``; turn it into a ``modality_specific``
            one (every modality's branch starting from the shared weights) before training.
    """

    path: Path
    split_features: bool = False


@dataclass(frozen=True)
class GuidanceConfig:
    """Guided training: every step's own pair runs with ``sgbm-voxel``'s confident matches of
    its right window as hints (:mod:`evstereo.stereo.guidance`), so that the net learns to use
    them; the losses' other passes (swapped and same-view pairs) run unguided. A run trained so
    is meant to be run as ``<run>+guided``.

    Attributes:
        strength, width: the guidance (:class:`evstereo.stereo.guidance.Guidance`).
        hint_block_px, hint_uniqueness: the hint matcher's SGBM block side (odd) and
            uniqueness ratio, as :class:`evstereo.eval.guided.GuidedMatcher`'s.
    """

    strength: float = 3.0
    width: float = 2.0
    hint_block_px: int = 11
    hint_uniqueness: int = 5

    def __post_init__(self) -> None:
        if not self.strength >= 0 or not self.width > 0:
            raise ConfigError(
                f"guidance.strength must be >= 0 and guidance.width > 0, got {self.strength} "
                f"and {self.width}"
            )
        if self.hint_block_px < 1 or self.hint_block_px % 2 == 0 or self.hint_uniqueness < 0:
            raise ConfigError(
                "guidance.hint_block_px must be odd and >= 1 and guidance.hint_uniqueness >= 0, "
                f"got {self.hint_block_px} and {self.hint_uniqueness}"
            )


@dataclass(frozen=True)
class SupervisedConfig:
    """The supervised loss of pre-training (:func:`evstereo.losses.supervised_loss`).

    Attributes:
        pyramid_weights: one weight per entry of the net's ``StereoOutput.pyramid`` (coarse
            to fine); ``None`` weighs every entry 1.
        beta: smooth-L1 transition, pixels.
    """

    pyramid_weights: tuple[float, ...] | None = None
    beta: float = 1.0

    def __post_init__(self) -> None:
        if not self.beta > 0:
            raise ConfigError(f"supervised.beta must be > 0, got {self.beta}")


@dataclass(frozen=True)
class OptimizerConfig:
    """Adam and its learning-rate schedule.

    Attributes:
        lr: peak learning rate (the paper: 1e-4).
        betas: Adam's (beta1, beta2).
        weight_decay: L2 penalty of Adam.
        schedule: ``"constant"``, ``"cosine"`` (from ``lr`` down to ``lr * min_lr_ratio`` at
            the last step) or ``"step"`` (times ``gamma`` every ``step_size`` steps).
        warmup_steps: linear warm-up from 0 before the schedule.
        min_lr_ratio: the cosine schedule's floor, a fraction of ``lr``.
        step_size, gamma: the step schedule.
        grad_clip: clip the global gradient norm to this (``None``: no clipping).
        recon_lr: peak learning rate of the reconstructor when ``data.recon_trainable`` (on the
            same schedule; ``None``: ``lr``).
    """

    lr: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    weight_decay: float = 0.0
    schedule: Literal["constant", "cosine", "step"] = "constant"
    warmup_steps: int = 0
    min_lr_ratio: float = 0.0
    step_size: int = 1000
    gamma: float = 0.5
    grad_clip: float | None = None
    recon_lr: float | None = None

    def __post_init__(self) -> None:
        if not self.lr > 0:
            raise ConfigError(f"optimizer.lr must be > 0, got {self.lr}")
        if self.recon_lr is not None and not self.recon_lr > 0:
            raise ConfigError(f"optimizer.recon_lr must be > 0, got {self.recon_lr}")
        if not all(0 <= b < 1 for b in self.betas):
            raise ConfigError(f"optimizer.betas must lie in [0, 1), got {self.betas}")
        if self.warmup_steps < 0 or self.step_size < 1:
            raise ConfigError(
                f"optimizer.warmup_steps must be >= 0 and step_size >= 1, got "
                f"{self.warmup_steps} and {self.step_size}"
            )
        if not 0 <= self.min_lr_ratio <= 1 or not 0 < self.gamma <= 1:
            raise ConfigError(
                f"optimizer.min_lr_ratio must be in [0, 1] and gamma in (0, 1], got "
                f"{self.min_lr_ratio} and {self.gamma}"
            )
        if self.grad_clip is not None and not self.grad_clip > 0:
            raise ConfigError(f"optimizer.grad_clip must be > 0, got {self.grad_clip}")


@dataclass(frozen=True)
class TrainConfig:
    """One training run.

    Attributes:
        data: :class:`DataConfig`.
        name: the run's name (the default run folder is ``runs/<name>``).
        mode: ``"supervised"`` (pre-training against ``disparity_left``) or
            ``"self_supervised"`` (the losses of :mod:`evstereo.losses`; reads no ground
            truth).
        model: the architecture: a :class:`StereoConfig` mapping, a path to a YAML file of
            one, a preset name ``"<net>-<size>"`` (``"aanet-cpu"``), or ``None`` to take it
            from ``init_from`` (with the right modality set from ``data.right_input`` and,
            with ``split_features``, ``feature_sharing: modality_specific``).
        init_from: :class:`InitConfig`, or ``None`` to start from random weights.
        loss: the self-supervised objective (:class:`evstereo.losses.LossConfig`).
        supervised: the supervised loss (:class:`SupervisedConfig`).
        optimizer: :class:`OptimizerConfig`.
        steps: optimizer steps in all.
        checkpoint_every: write ``checkpoint.pt`` every this many steps (and at the end).
        eval_every: evaluate on ``data.val_dir`` every this many steps (0: only at the end).
        log_every: log the training losses every this many steps.
        seed: seeds model initialisation, the sampler and the crops (rank ``r`` adds ``r``
            to the global RNGs' seed).
        device: ``"auto"`` (CUDA when available), ``"cpu"`` or ``"cuda"``.
        threads: ``torch.set_num_threads`` for this process (``None``: leave torch's default).
        out_dir: the run folder (``None``: ``runs/<name>``); the CLI's ``--out`` wins.
        log_dir: TensorBoard event folder (``None``: ``<run>/tensorboard``).
        tensorboard: write TensorBoard scalars when tensorboard is installed
            (``metrics.jsonl`` is written always).
        progress: show a progress bar (on a terminal only).
        find_unused_parameters: passed to DistributedDataParallel. Keep it true for nets with
            parameters that take no part in the loss (the AANet-style net's last fusion
            computes coarse outputs it never uses): without it DDP silently skips the
            all-reduce of their gradient buckets and the replicas drift apart (the loop checks
            they agree after step 1 and at every checkpoint, and stops if not).
        row: the Table 1 row this run belongs to (the ``row:`` block of a ``configs/table1``
            config: label, front end, net, losses, parent, seeds; checked by
            :func:`evstereo.eval.table1.read_table1_config`). Training ignores it; it is kept
            in the saved config and the model card so that a run names its row.
        guidance: :class:`GuidanceConfig` to train with ``sgbm-voxel`` hints, or ``None``.
    """

    data: DataConfig
    name: str = "train"
    mode: Literal["supervised", "self_supervised"] = "supervised"
    model: Any = None
    init_from: InitConfig | None = None
    loss: LossConfig = field(default_factory=LossConfig)
    supervised: SupervisedConfig = field(default_factory=SupervisedConfig)
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    steps: int = 1000
    checkpoint_every: int = 500
    eval_every: int = 0
    log_every: int = 10
    seed: int = 0
    device: Literal["auto", "cpu", "cuda"] = "auto"
    threads: int | None = None
    out_dir: Path | None = None
    log_dir: Path | None = None
    tensorboard: bool = True
    progress: bool = True
    find_unused_parameters: bool = True
    row: dict[str, Any] | None = None
    guidance: GuidanceConfig | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", _resolve_model(self.model))
        if self.guidance is not None and self.data.right_input == "gray":
            raise ConfigError(
                "guidance needs event windows to match (sgbm-voxel); data.right_input is gray"
            )
        if self.mode not in ("supervised", "self_supervised"):
            raise ConfigError(f"mode must be 'supervised' or 'self_supervised', got {self.mode!r}")
        if self.device not in ("auto", "cpu", "cuda"):
            raise ConfigError(f"device must be 'auto', 'cpu' or 'cuda', got {self.device!r}")
        if self.steps < 1:
            raise ConfigError(f"steps must be >= 1, got {self.steps}")
        for name in ("checkpoint_every", "log_every"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.eval_every < 0:
            raise ConfigError(f"eval_every must be >= 0, got {self.eval_every}")
        if self.threads is not None and self.threads < 1:
            raise ConfigError(f"threads must be >= 1, got {self.threads}")
        if self.mode != "self_supervised" and self.data.loss_recon is not None:
            raise ConfigError(
                f"data.loss_recon changes the self-supervised losses; mode {self.mode!r} has none"
            )
        if self.mode == "self_supervised" and self.data.right_input == "gray":
            raise ConfigError(
                "mode 'self_supervised' reads no ground truth, and the right gray frame is "
                "ground-truth-only in synthetic data: set data.right_input to 'voxel' or 'recon'"
            )
        if self.model is None and self.init_from is None:
            raise ConfigError(
                "give the architecture as 'model' (a StereoConfig mapping, a YAML path or a "
                "preset like 'aanet-cpu'), or 'init_from' weights to take it from"
            )
        if self.model is not None and self.init_from is not None:
            if self.init_from.split_features and self.model.feature_sharing != (
                "modality_specific"
            ):
                raise ConfigError(
                    "init_from.split_features turns the net modality-specific, but "
                    f"model.feature_sharing is '{self.model.feature_sharing}'"
                )
        if self.model is not None:
            check_right_modality(self.model, self.data)

    def run_dir(self) -> Path:
        """``out_dir``, or ``runs/<name>``."""
        return self.out_dir if self.out_dir is not None else Path("runs") / self.name


def _resolve_model(model: Any) -> StereoConfig | None:
    """A :class:`StereoConfig` from a mapping, a YAML path or a preset name (or None)."""
    if model is None or isinstance(model, StereoConfig):
        return model
    if isinstance(model, Mapping):
        return from_dict(StereoConfig, model, where="model")
    if isinstance(model, (str, Path)):
        text = str(model)
        if Path(text).suffix in (".yaml", ".yml"):
            return load_config(StereoConfig, text)
        name, sep, size = text.rpartition("-")
        if sep and name:
            return config_from_name(name, size)
        raise ConfigError(
            f"model {text!r} is neither a .yaml file nor a preset '<net>-<size>' (e.g. 'aanet-cpu')"
        )
    raise ConfigError(
        f"model must be a mapping, a YAML path or a preset name, got {type(model).__name__}"
    )


def check_right_modality(model: StereoConfig, data: DataConfig) -> None:
    """Raise :class:`ConfigError` unless the net's inputs fit the data's.

    The left input is the RGB frame (3 channels) or its luminance (1 channel); the right
    modality's kind and channels must be those of ``data.right_input``.
    """
    left = model.left_modality
    if left.kind != "image" or left.channels not in (1, 3):
        raise ConfigError(
            f"the left input is an intensity frame: model.left_modality must be kind 'image' "
            f"with 1 or 3 channels, got {left.kind!r} with {left.channels}"
        )
    wanted = right_modality(data.right_input, data.num_bins)
    kind, channels = wanted["kind"], wanted["channels"]
    right = model.right_modality
    if (right.kind, right.channels) != (kind, channels):
        raise ConfigError(
            f"data.right_input '{data.right_input}' gives a '{kind}' input with {channels} "
            f"channel(s), but model.right_modality is {right.kind!r} with {right.channels}"
        )


def right_modality_for(data: DataConfig) -> dict[str, Any]:
    """The ``right_modality`` mapping that ``data.right_input`` calls for."""
    return right_modality(data.right_input, data.num_bins)


def load_train_config(path: str | Path | None, overrides: tuple[str, ...] = ()) -> TrainConfig:
    """Load a :class:`TrainConfig` from YAML with dotted ``key=value`` overrides.

    Raises:
        ConfigError: unknown keys (named), wrong types, bad values, a missing file.
    """
    return load_config(TrainConfig, path, overrides)


def with_model(config: TrainConfig, model: StereoConfig) -> TrainConfig:
    """``config`` with its architecture resolved to ``model``."""
    return dataclasses.replace(config, model=model)


RESUMABLE_CHANGES = (
    "steps",
    "checkpoint_every",
    "eval_every",
    "log_every",
    "device",
    "threads",
    "out_dir",
    "log_dir",
    "tensorboard",
    "progress",
    "data.workers",
    "data.val_dir",
    "data.val_max_samples",
)
"""Config keys a resumed run may change; any other difference is a ConfigError."""


def _flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict) and key != "model":
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def resume_config(saved: TrainConfig, given: TrainConfig | None) -> TrainConfig:
    """The config a resumed run goes on with: the checkpoint's, with the allowed changes of
    ``given`` (see :data:`RESUMABLE_CHANGES`); ``init_from`` and an unset ``model`` of
    ``given`` are ignored.

    Raises:
        ConfigError: ``given`` differs from the checkpoint in a key that must not change.
    """
    if given is None:
        return saved
    old, new = _flatten(to_dict(saved)), _flatten(to_dict(given))
    if given.model is None:
        new["model"] = old["model"]
    changed = sorted(
        k
        for k in set(old) | set(new)
        if old.get(k) != new.get(k)
        and not k.startswith(("init_from", "row."))
        and k not in ("name", "row")
    )
    fixed = [k for k in changed if k not in RESUMABLE_CHANGES]
    if fixed:
        details = ", ".join(f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in fixed[:6])
        raise ConfigError(
            f"cannot resume with a config that changes {fixed} ({details}); only "
            f"{list(RESUMABLE_CHANGES)} may change. Use another --out for a new run."
        )
    merged = {**to_dict(saved)}
    for key in changed:
        node, parts = merged, key.split(".")
        for part in parts[:-1]:
            node = node[part]
        node[parts[-1]] = _lookup(to_dict(given), parts)
    return from_dict(TrainConfig, merged, where="resumed config")


def _lookup(data: dict[str, Any], parts: list[str]) -> Any:
    for part in parts:
        data = data[part]
    return data
