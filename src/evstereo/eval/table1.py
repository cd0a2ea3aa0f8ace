"""The rows of Table 1, read from the ``row:`` block of each config under ``configs/table1/``.

Every Table 1 config says what row it is in a ``row:`` block (:class:`RowSpec`): its label, the
right input's front end (``e2vid``, ``firenet``, ``voxel``, or ``gray`` for the intensity-intensity
rows), the net, the losses, the feature sharing, the config it starts from (``parent``), the seeds
to train, and ``paper_row`` (``baseline``, ``gd+sm*``, ``all``, ``all*``, ``upper``) when it
stands for one of the paper's rows; without ``paper_row`` it is a sweep row (the appendix). A
config is either a training config (a :class:`~evstereo.train.TrainConfig` with the block
beside its keys) or an evaluation-only row (a baseline: the parent's weights evaluated with the
right input of its ``evaluate:`` block, :class:`EvaluateSpec`).

Run folders: seed ``k`` of config ``<stem>`` is trained into ``<runs>/<stem>/seed<k>``
(:func:`run_dir`). It starts from the parent's seed ``k`` when the parent lists that seed, else
from the parent's first seed (:func:`parent_seed`), so three fine-tuning seeds can share one
pre-training. :func:`train_plan` gives the commands in an order that trains each run after the
one it starts from.

This module reads YAML only (no training code): the strict check of the training keys is
:func:`evstereo.train.load_train_config`'s.

Examples:
    >>> spec = row_spec({"label": "all*", "recon": "voxel", "network": "aanet",
    ...                  "losses": "gd+sm+cc+itn", "features": "modality_specific",
    ...                  "parent": "voxel-gd+sm-star", "seeds": [0, 1, 2], "paper_row": "all*"})
    >>> spec.seeds, spec.is_paper_row
    ((0, 1, 2), True)
    >>> run_dir("runs/table1", "voxel-star", 2).as_posix()
    'runs/table1/voxel-star/seed2'
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from evstereo.config import from_dict, read_yaml
from evstereo.errors import ConfigError

PAPER_ROWS = ("baseline", "gd+sm*", "all", "all*", "upper")
"""The paper's rows, in its order."""
FRONT_ENDS = ("e2vid", "firenet", "voxel", "gray", "filter")
"""Right inputs of a row: a learned reconstruction, the voxel grid fed directly, the right
sensor's gray frame (``upper`` and pre-training only), or the non-learned filter reconstruction
(a sweep row)."""
NETWORKS = ("aanet", "deeppruner")
LOSSES = ("none", "gd+sm", "gd+sm+cc+itn", "supervised")

PaperRow = Literal["baseline", "gd+sm*", "all", "all*", "upper"]


@dataclass(frozen=True)
class RowSpec:
    """A config's ``row:`` block.

    Attributes:
        label: the row's name in the tables (unique over the configs).
        recon: the right input's front end: ``e2vid``, ``firenet``, ``voxel``, ``gray`` or
            ``filter`` (see :data:`FRONT_ENDS`).
        network: ``aanet`` or ``deeppruner``.
        losses: ``none`` (evaluation only), ``gd+sm``, ``gd+sm+cc+itn`` (self-supervised)
            or ``supervised`` (ground truth).
        features: ``shared`` or ``modality_specific`` (the paper's ``*``).
        parent: the config stem whose run this one starts from (``None``: from scratch).
        seeds: the seeds to train and report (mean and standard deviation over them).
        paper_row: the paper's row this config stands for, or ``None`` for a sweep row.
        about: one sentence on what the row is.
        why: the explanation of the row's reading, by verdict (keys among
            :data:`evstereo.eval.table1_read.VERDICTS`: ``agrees``, ``disagrees``,
            ``undecided``, ``met``, ``not met``, ...); the page shows the one for the verdict
            the figures give, so a sentence written for one outcome never stands beside another.
    """

    label: str
    recon: Literal["e2vid", "firenet", "voxel", "gray", "filter"]
    network: Literal["aanet", "deeppruner"]
    losses: Literal["none", "gd+sm", "gd+sm+cc+itn", "supervised"]
    features: Literal["shared", "modality_specific"]
    parent: str | None = None
    seeds: tuple[int, ...] = (0,)
    paper_row: PaperRow | None = None
    about: str = ""
    why: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from evstereo.eval.table1_read import VERDICTS

        unknown = sorted(set(self.why) - set(VERDICTS))
        if unknown:
            raise ConfigError(f"row.why has keys {unknown}; a key is one of {list(VERDICTS)}")
        if any(not isinstance(v, str) or not v.strip() for v in self.why.values()):
            raise ConfigError("row.why maps each verdict to a non-empty sentence")
        if not self.label.strip():
            raise ConfigError("row.label must not be empty")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(
                f"row.seeds must be a non-empty list of distinct seeds, got {self.seeds}"
            )
        if self.paper_row in ("gd+sm*", "all*") and self.features != "modality_specific":
            raise ConfigError(f"row.paper_row {self.paper_row!r} has features per modality")
        if self.paper_row in ("baseline", "all") and self.features != "shared":
            raise ConfigError(f"row.paper_row {self.paper_row!r} has shared features")
        wanted = {"baseline": "none", "gd+sm*": "gd+sm", "all": "gd+sm+cc+itn"}
        wanted |= {"all*": "gd+sm+cc+itn", "upper": "supervised"}
        if self.paper_row is not None and self.losses != wanted[self.paper_row]:
            raise ConfigError(
                f"row.paper_row {self.paper_row!r} needs losses {wanted[self.paper_row]!r}, "
                f"got {self.losses!r}"
            )

    @property
    def is_paper_row(self) -> bool:
        return self.paper_row is not None


@dataclass(frozen=True)
class EvaluateSpec:
    """The ``evaluate:`` block of an evaluation-only row: the parent's weights, unchanged, fed
    this right input.

    Attributes:
        right_input: ``recon`` (a reconstruction of the right voxel grid).
        recon: the reconstructor (``e2vid``, ``firenet``, ``filter``).
        recon_history: earlier 50 ms windows the reconstructor steps through first.
        recon_weights: reconstruction weights instead of the shipped ones (repository path).
    """

    right_input: Literal["recon"] = "recon"
    recon: str = "firenet"
    recon_history: int = 0
    recon_weights: Path | None = None


def row_spec(block: Mapping[str, Any], where: str = "row") -> RowSpec:
    """A :class:`RowSpec` from a ``row:`` mapping, strictly (unknown keys are errors)."""
    return from_dict(RowSpec, block, where=where)


@dataclass(frozen=True)
class Table1Config:
    """One config under ``configs/table1/`` with its row block.

    Attributes:
        stem: the file name without ``.yaml`` (the run folder's name).
        path: the YAML file.
        row: its :class:`RowSpec`.
        raw: the file's mapping as read (training keys unchecked here).
        evaluate: the :class:`EvaluateSpec` of an evaluation-only row, else ``None``.
    """

    stem: str
    path: Path
    row: RowSpec
    raw: Mapping[str, Any]
    evaluate: EvaluateSpec | None = None

    @property
    def trains(self) -> bool:
        """Whether this row has runs of its own to train (not evaluation-only)."""
        return self.evaluate is None

    def init_parent(self) -> str | None:
        """The config stem that ``init_from.path`` reads (``<runs>/<stem>/seed<k>/...``)."""
        path = (self.raw.get("init_from") or {}).get("path")
        if not path:
            return None
        parts = Path(str(path)).parts
        return parts[-3] if len(parts) >= 3 and parts[-2].startswith("seed") else None


def read_table1_config(path: str | Path) -> Table1Config:
    """Read one config and its row block.

    Raises:
        ConfigError: no ``row:`` block, a bad block, or an evaluation-only row with other keys.
    """
    path = Path(path)
    raw = read_yaml(path)
    if not isinstance(raw.get("row"), Mapping):
        raise ConfigError(f"{path} has no 'row:' block (label, recon, network, losses, ...)")
    spec = row_spec(raw["row"], where=f"{path}: row")
    evaluate = None
    if "evaluate" in raw:
        extra = sorted(set(raw) - {"row", "evaluate"})
        if extra:
            raise ConfigError(
                f"{path}: an evaluation-only row has keys row and evaluate, not {extra}"
            )
        evaluate = from_dict(EvaluateSpec, raw["evaluate"] or {}, where=f"{path}: evaluate")
        if spec.parent is None:
            raise ConfigError(f"{path}: an evaluation-only row needs row.parent (whose weights)")
    return Table1Config(path.stem, path, spec, raw, evaluate)


def load_table1(config_dir: str | Path) -> dict[str, Table1Config]:
    """Every ``*.yaml`` of ``config_dir`` by stem, checked together: unique labels, parents
    that exist, at most one config per paper cell (``paper_row``, ``recon``, ``network``),
    and each training config's ``init_from`` naming its ``row.parent``.

    Raises:
        ConfigError: any of those broken (the message names the config).
    """
    configs = {p.stem: read_table1_config(p) for p in sorted(Path(config_dir).glob("*.yaml"))}
    labels: dict[str, str] = {}
    cells: dict[tuple[str, str, str], str] = {}
    for stem, config in configs.items():
        row = config.row
        if row.label in labels:
            raise ConfigError(f"{stem} and {labels[row.label]} share the label {row.label!r}")
        labels[row.label] = stem
        if row.parent is not None and row.parent not in configs:
            raise ConfigError(f"{stem}: row.parent {row.parent!r} is not a config in {config_dir}")
        if not config.trains and row.parent is not None:
            unknown = sorted(set(row.seeds) - set(configs[row.parent].row.seeds))
            if unknown:
                raise ConfigError(
                    f"{stem}: an evaluation-only row reports its parent's seeds; {unknown} are "
                    f"not among {row.parent}'s {list(configs[row.parent].row.seeds)}"
                )
        if config.trains and config.init_parent() != row.parent:
            raise ConfigError(
                f"{stem}: init_from.path reads {config.init_parent()!r}, row.parent says "
                f"{row.parent!r}; init_from.path must be <runs>/<parent>/seed<k>/model.safetensors"
            )
        if row.paper_row is not None:
            cell = (row.paper_row, row.recon, row.network)
            if cell in cells:
                raise ConfigError(f"{stem} and {cells[cell]} both stand for paper cell {cell}")
            cells[cell] = stem
    for stem in configs:
        _ancestors(stem, configs)
    return configs


def _ancestors(stem: str, configs: Mapping[str, Table1Config]) -> list[str]:
    chain, node = [], configs[stem].row.parent
    while node is not None:
        if node in chain or node == stem:
            raise ConfigError(f"{stem}: its parents form a loop ({' -> '.join(chain)})")
        chain.append(node)
        node = configs[node].row.parent
    return chain


def run_dir(runs: str | Path, stem: str, seed: int) -> Path:
    """The run folder of seed ``seed`` of config ``stem``: ``<runs>/<stem>/seed<seed>``."""
    return Path(runs) / stem / f"seed{seed}"


def parent_seed(parent: RowSpec, seed: int) -> int:
    """The parent's seed that seed ``seed`` of a child starts from: the same seed when the
    parent has it, else the parent's first."""
    return seed if seed in parent.seeds else parent.seeds[0]


def weights_dir(
    configs: Mapping[str, Table1Config], runs: str | Path, stem: str, seed: int
) -> Path:
    """The run folder whose weights seed ``seed`` of ``stem`` is evaluated with: its own, or
    for an evaluation-only row the parent's (:func:`parent_seed`)."""
    config = configs[stem]
    if config.trains:
        return run_dir(runs, stem, seed)
    parent = config.row.parent
    assert parent is not None  # checked by read_table1_config
    return weights_dir(configs, runs, parent, parent_seed(configs[parent].row, seed))


def _shown(path: Path, root: Path | None) -> str:
    if root is not None:
        try:
            return path.resolve().relative_to(root.resolve()).as_posix()
        except ValueError:
            pass
    return str(path)


def train_command(
    configs: Mapping[str, Table1Config],
    stem: str,
    seed: int,
    runs: str | Path = "runs/table1",
    root: Path | None = None,
) -> str:
    """The command that trains seed ``seed`` of config ``stem`` into its run folder (the seed
    and, when it is not the config's own, the parent's run set with ``--set``)."""
    config = configs[stem]
    args = ["uv", "run", "evstereo", "train", "--config", _shown(config.path, root)]
    args += ["--out", run_dir(runs, stem, seed).as_posix(), "--set", f"seed={seed}"]
    parent = config.row.parent
    if parent is not None:
        source = run_dir(runs, parent, parent_seed(configs[parent].row, seed)) / "model.safetensors"
        if str(config.raw["init_from"]["path"]) != source.as_posix():
            args += ["--set", f"init_from.path={source.as_posix()}"]
    return shlex.join(args)


def rows_needed(configs: Mapping[str, Table1Config], stems: list[str]) -> list[tuple[str, int]]:
    """The ``(stem, seed)`` runs that evaluating ``stems`` needs, parents included, each after
    the run it starts from."""
    order: list[tuple[str, int]] = []

    def visit(stem: str, seed: int) -> None:
        config = configs[stem]
        parent = config.row.parent
        if parent is not None:
            visit(parent, parent_seed(configs[parent].row, seed))
        if config.trains and (stem, seed) not in order:
            order.append((stem, seed))

    for stem in stems:
        for seed in configs[stem].row.seeds:
            visit(stem, seed)
    return order


def train_plan(
    configs: Mapping[str, Table1Config],
    stems: list[str],
    runs: str | Path = "runs/table1",
    root: Path | None = None,
) -> list[str]:
    """The training commands of every run that ``stems`` need, in an order that trains each
    after the run it starts from (see :func:`rows_needed`)."""
    return [train_command(configs, s, k, runs, root) for s, k in rows_needed(configs, stems)]


def paper_stems(configs: Mapping[str, Table1Config]) -> list[str]:
    """The stems of the paper rows, in the table's order: net, then front end, then row."""
    order = {name: k for k, name in enumerate(PAPER_ROWS)}
    fronts = {name: k for k, name in enumerate(("gray", "firenet", "e2vid", "voxel", "filter"))}
    nets = {name: k for k, name in enumerate(NETWORKS)}
    paper = [s for s, c in configs.items() if c.row.paper_row is not None]
    return sorted(
        paper,
        key=lambda s: (
            nets[configs[s].row.network],
            fronts[configs[s].row.recon],
            order[str(configs[s].row.paper_row)],
        ),
    )


def sweep_stems(configs: Mapping[str, Table1Config]) -> list[str]:
    """The stems of the sweep rows (no ``paper_row``), by net, front end and label."""
    return sorted(
        (s for s, c in configs.items() if c.row.paper_row is None),
        key=lambda s: (configs[s].row.network, configs[s].row.recon, configs[s].row.label),
    )
