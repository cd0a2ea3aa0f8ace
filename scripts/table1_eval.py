"""Evaluation of the Table 1 runs for scripts/results_table1.py: one seed of a config on a data
set (cached beside its weights), and SGBM / edge-sgbm on the paper rows' right inputs (cached
under ``<runs>/classical/``)."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from evstereo.eval.table1 import Table1Config, run_dir, weights_dir
from evstereo.eval.table1_read import METRICS
from evstereo.fileio import atomic_paths

ROOT = Path(__file__).resolve().parents[1]
WEIGHTS = "model.safetensors"


def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def cached(
    cache: Path, key: dict[str, Any], refresh: bool, compute: Callable[[], dict[str, Any]]
) -> dict[str, Any]:
    """The figures stored in ``cache`` when its ``key`` is ``key`` (and not ``refresh``), else
    ``{"status": "ok", "key": key, **compute()}``, written to ``cache`` first."""
    if cache.is_file() and not refresh:
        stored = json.loads(cache.read_text(encoding="utf-8"))
        if stored.get("key") == key:
            return stored
    out = {"status": "ok", "key": key, **compute()}
    cache.parent.mkdir(parents=True, exist_ok=True)
    with atomic_paths(cache) as (tmp,):
        tmp.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return out


def std_ratio_recorder() -> Any:
    """An ``on_frame`` callback of :func:`evaluate_stereo` that keeps predicted and true
    disparity over valid pixels; ``ratio()`` gives pred std / gt std (the range check)."""
    import numpy as np

    pred: list[Any] = []
    gt: list[Any] = []

    def on_frame(frame: Any) -> None:
        valid = np.isfinite(frame.ground_truth) & np.isfinite(frame.disparity)
        pred.append(frame.disparity[valid].astype(np.float64))
        gt.append(frame.ground_truth[valid].astype(np.float64))

    def ratio() -> float:
        p, g = np.concatenate(pred), np.concatenate(gt)
        return float(p.std() / max(g.std(), 1e-9))

    on_frame.ratio = ratio  # type: ignore[attr-defined]
    return on_frame


def pipeline_for(config: Table1Config, folder: Path) -> Any:
    """The matcher of one seed: the run's own pipeline, or for an evaluation-only row the
    parent's weights with the row's right input."""
    from evstereo.pipeline import ModelInputs, StereoPipeline
    from evstereo.stereo.weights import load_stereo_weights, read_card

    if config.evaluate is None:
        return StereoPipeline.load(folder)
    spec = config.evaluate
    card = read_card(folder / WEIGHTS)
    inputs = ModelInputs(
        left_channels=int(card["architecture"]["left_modality"]["channels"]),
        right=spec.right_input,
        recon=spec.recon,
        recon_pretrained=True,
        recon_history=spec.recon_history,
        recon_weights=None if spec.recon_weights is None else str(ROOT / spec.recon_weights),
    )
    net = load_stereo_weights(folder / WEIGHTS)
    return StereoPipeline(net, inputs, card=card, source=str(folder))


def evaluate_seed(
    configs: dict[str, Table1Config],
    stem: str,
    seed: int,
    runs: Path,
    data: str,
    split: str,
    refresh: bool,
) -> dict[str, Any]:
    """One seed's figures on ``data`` (cached): ``{"status": "ok", "epe", ...}`` or
    ``{"status": "missing", "reason"}``."""
    from evstereo.eval.stereo_eval import evaluate_stereo

    folder = weights_dir(configs, runs, stem, seed)
    if not (folder / WEIGHTS).is_file():
        why = "unfinished" if (folder / "checkpoint.pt").is_file() else "absent"
        return {"status": "missing", "reason": f"run {folder.as_posix()} {why}"}
    if not Path(data).is_dir():
        return {"status": "missing", "reason": f"{split} set {data} absent"}
    config = configs[stem]
    needed = None if config.evaluate is None else config.evaluate.recon_weights
    if needed is not None and not (ROOT / needed).is_file():
        return {"status": "missing", "reason": f"reconstruction weights {needed} absent"}
    key = {
        "weights_sha256": sha256(folder / WEIGHTS),
        "data_dir": str(data),
        "evaluate": None if config.evaluate is None else str(config.evaluate),
    }

    def compute() -> dict[str, Any]:
        on_frame = std_ratio_recorder()
        result = evaluate_stereo(pipeline_for(config, folder), data, on_frame=on_frame)
        return {
            "run": folder.as_posix(),
            **{k: float(result[k]) for k in METRICS},
            "n_frames": int(result["n_frames"]),
            "std_ratio": on_frame.ratio(),
        }

    return cached(run_dir(runs, stem, seed) / f"eval-{split}.json", key, refresh, compute)


def classical_inputs(configs: dict[str, Table1Config], stems: list[str]) -> list[dict[str, Any]]:
    """SGBM's right inputs: one per front end of the paper rows (e2vid, firenet, voxel), with
    the history windows and weights of that front end's ``all*`` row (else its first row)."""
    chosen: dict[str, dict[str, Any]] = {}
    for stem in sorted(stems, key=lambda s: configs[s].row.paper_row != "all*"):
        config = configs[stem]
        recon = config.row.recon
        if recon in chosen or recon not in ("e2vid", "firenet", "voxel"):
            continue
        data = dict(config.raw.get("data") or {})
        if config.evaluate is not None:
            data = {"right_input": "recon", **vars(config.evaluate)}
        history = int(data.get("recon_history") or 0)
        weights = data.get("recon_weights")
        right = "voxel" if recon == "voxel" else f"recon:{recon}"
        chosen[recon] = {
            "recon": recon,
            "right": right,
            "recon_history": history,
            "recon_weights": None if weights is None else str(weights),
        }
    return [chosen[r] for r in ("firenet", "e2vid", "voxel") if r in chosen]


def evaluate_classical(
    name: str, spec: dict[str, Any], runs: Path, data: str, refresh: bool
) -> dict[str, Any]:
    """SGBM (``spec``'s right input) or edge-sgbm on the test set, cached under
    ``<runs>/classical/``."""
    from evstereo.eval.stereo_eval import evaluate_stereo

    if not Path(data).is_dir():
        return {"status": "missing", "reason": f"test set {data} absent"}
    key = {"name": name, **spec, "data_dir": str(data)}
    slug = "-".join(
        str(v) for v in (name, spec.get("right", "events"), spec.get("recon_history", 0))
    )
    cache = runs / "classical" / (slug.replace(":", "_").replace("/", "_") + ".json")
    options: dict[str, Any] = {}
    if name == "sgbm":
        weights = spec["recon_weights"]
        options = {
            "right": spec["right"],
            "recon_history": spec["recon_history"],
            "recon_weights": None if weights is None else str(ROOT / weights),
        }

    def compute() -> dict[str, Any]:
        result = evaluate_stereo(name, data, **options)
        return {
            **{k: float(result[k]) for k in METRICS},
            "n_frames": int(result["n_frames"]),
            "right_input": str(result["right_input"]),
        }

    return cached(cache, key, refresh, compute)


class ConstantMatcher:
    """The floor a learned row must beat: one disparity (pixels) at every pixel of every frame.

    Attributes:
        value: the disparity, pixels (the validation set's mean true disparity, so that the
            test set chooses nothing).
    """

    def __init__(self, value: float) -> None:
        from evstereo.inputs import ModelInputs

        self.value = float(value)
        self.name = "constant"
        self.max_disp_px = self.value
        self.inputs = ModelInputs(right="voxel")
        self.right_label = f"none (the disparity {self.value:.3f} px everywhere)"

    def describe(self) -> str:
        return f"constant {self.value:.3f} px"

    def disparity_batch(self, batch: Any) -> Any:
        """``(N, 1, H, W)`` float32, every pixel :attr:`value`."""
        import torch

        left = batch["left"]
        return torch.full((left.shape[0], 1, *left.shape[-2:]), self.value, dtype=torch.float32)

    def disparity(self, left: Any, events: Any, **_: Any) -> Any:
        import numpy as np

        return np.full(left.shape[:2], self.value, np.float32)


def mean_true_disparity(data: str) -> float:
    """Mean of the valid (finite, > 0) left ground-truth disparity over a data set's frames,
    pixels."""
    import numpy as np

    from evstereo.data import SyntheticStereo

    dataset = SyntheticStereo(data, with_ground_truth=True)
    total, count = 0.0, 0
    for k in range(len(dataset)):
        truth = dataset[k]["disparity_left"].numpy()
        valid = np.isfinite(truth) & (truth > 0)
        total += float(truth[valid].sum(dtype=np.float64))
        count += int(valid.sum())
    return total / count


def evaluate_constant(test: str, val: str, runs: Path, refresh: bool) -> dict[str, Any]:
    """The :class:`ConstantMatcher` floor at the validation set's mean true disparity, on the
    test set (cached under ``<runs>/classical/constant.json``)."""
    from evstereo.eval.stereo_eval import evaluate_stereo

    for split, data in (("test", test), ("validation", val)):
        if not Path(data).is_dir():
            return {"status": "missing", "reason": f"{split} set {data} absent"}
    key = {"name": "constant", "data_dir": str(test), "value_from": str(val)}

    def compute() -> dict[str, Any]:
        value = mean_true_disparity(val)
        result = evaluate_stereo(ConstantMatcher(value), test)
        return {
            "value": value,
            **{k: float(result[k]) for k in METRICS},
            "n_frames": int(result["n_frames"]),
        }

    return cached(runs / "classical" / "constant.json", key, refresh, compute)
