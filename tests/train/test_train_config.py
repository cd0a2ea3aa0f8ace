"""TrainConfig: strict loading, resolution of the architecture, cross-field checks, resume rules."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from evstereo.config import from_dict, to_dict
from evstereo.errors import ConfigError
from evstereo.stereo import StereoConfig
from evstereo.train import TrainConfig, load_train_config
from evstereo.train.config import OptimizerConfig, resume_config
from evstereo.train.optim import lr_factor
from tests.train.train_helpers import tiny_config, tiny_model

pytestmark = pytest.mark.usefixtures("one_thread")

ROOT = Path(__file__).resolve().parents[2]
TINY = tiny_model()


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_defaults_are_the_papers_optimizer():
    cfg = from_dict(TrainConfig, {"data": {"train_dir": "d"}, "model": tiny_model()})
    assert cfg.optimizer.lr == 1e-4 and cfg.optimizer.betas == (0.9, 0.999)
    assert cfg.mode == "supervised" and cfg.data.right_input == "gray"
    data = {"train_dir": "d", "right_input": "recon"}
    preset = from_dict(TrainConfig, {"data": data, "model": "aanet-cpu"})
    assert isinstance(preset.model, StereoConfig) and preset.model.widths == (24, 32, 48)
    assert cfg.run_dir() == Path("runs/train")


@pytest.mark.parametrize(
    ("data", "named"),
    [
        ({"data": {"train_dir": "d"}, "model": TINY, "stepz": 3}, "stepz"),
        ({"data": {"train_dir": "d", "bogus": 1}, "model": TINY}, "bogus"),
        ({"data": {"train_dir": "d"}, "model": TINY, "loss": {"weight_xx": 1}}, "weight_xx"),
        ({"data": {"train_dir": "d"}, "model": {"name": "aanet", "widthz": [1]}}, "widthz"),
    ],
)
def test_unknown_keys_are_named(data, named):
    with pytest.raises(ConfigError, match=named):
        from_dict(TrainConfig, data)


def test_override_with_an_unknown_key_is_named(tmp_path):
    path = _write(tmp_path / "c.yaml", {"data": {"train_dir": "d"}, "model": tiny_model()})
    with pytest.raises(ConfigError, match="optimiser"):
        load_train_config(path, ("optimiser.lr=1e-3",))
    cfg = load_train_config(path, ("optimizer.lr=3e-4", "steps=20"))
    assert cfg.optimizer.lr == 3e-4 and cfg.steps == 20


def test_wrong_types_and_values():
    base = {"data": {"train_dir": "d"}, "model": TINY}
    with pytest.raises(ConfigError, match="steps"):
        from_dict(TrainConfig, {**base, "steps": "many"})
    with pytest.raises(ConfigError, match="mode"):
        from_dict(TrainConfig, {**base, "mode": "unsupervised"})
    with pytest.raises(ConfigError, match="batch_size"):
        from_dict(TrainConfig, {**base, "data": {"train_dir": "d", "batch_size": 0}})
    with pytest.raises(ConfigError, match="data.train_dir .a folder., data.generator, or both"):
        from_dict(TrainConfig, {"data": {}, "model": TINY})


def test_self_supervised_refuses_the_ground_truth_gray_frame():
    with pytest.raises(ConfigError, match="ground-truth-only"):
        from_dict(
            TrainConfig,
            {"data": {"train_dir": "d"}, "mode": "self_supervised", "model": tiny_model()},
        )


def test_right_modality_must_fit_the_data():
    with pytest.raises(ConfigError, match="right_input 'voxel'.*5 channel"):
        from_dict(
            TrainConfig,
            {"data": {"train_dir": "d", "right_input": "voxel"}, "model": tiny_model("voxel", 3)},
        )
    with pytest.raises(ConfigError, match="left_modality"):
        model = tiny_model("recon", 1, left_modality={"kind": "voxel", "channels": 5})
        from_dict(TrainConfig, {"data": {"train_dir": "d", "right_input": "recon"}, "model": model})


def test_architecture_from_a_yaml_file_or_nowhere(tmp_path):
    path = _write(tmp_path / "net.yaml", tiny_model())
    cfg = from_dict(TrainConfig, {"data": {"train_dir": "d"}, "model": str(path)})
    assert cfg.model.widths == (8, 8, 8)
    with pytest.raises(ConfigError, match="architecture"):
        from_dict(TrainConfig, {"data": {"train_dir": "d"}})
    with pytest.raises(ConfigError, match="neither a .yaml file nor a preset"):
        from_dict(TrainConfig, {"data": {"train_dir": "d"}, "model": "aanet"})
    with pytest.raises(ConfigError, match="split_features"):
        from_dict(
            TrainConfig,
            {
                "data": {"train_dir": "d"},
                "model": tiny_model(),
                "init_from": {"path": "x.pt", "split_features": True},
            },
        )


def test_round_trip_through_plain_data(tmp_path):
    cfg = tiny_config(tmp_path, tmp_path / "run")
    again = from_dict(TrainConfig, to_dict(cfg))
    assert again == cfg


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "train").glob("*.yaml")))
def test_shipped_configs_load(path):
    cfg = load_train_config(path)
    assert cfg.steps >= 1


def test_lr_schedules():
    cos = lr_factor(OptimizerConfig(schedule="cosine", min_lr_ratio=0.1), total_steps=11)
    assert cos(0) == pytest.approx(1.0) and cos(10) == pytest.approx(0.1)
    assert cos(5) == pytest.approx(0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * 0.5)))
    step = lr_factor(OptimizerConfig(schedule="step", step_size=3, gamma=0.5), total_steps=10)
    assert [step(k) for k in (0, 2, 3, 6)] == [1.0, 1.0, 0.5, 0.25]
    warm = lr_factor(OptimizerConfig(warmup_steps=4), total_steps=10)
    assert [warm(k) for k in (0, 3, 4, 9)] == [0.25, 1.0, 1.0, 1.0]


def test_resume_config_allows_only_bookkeeping_changes(tmp_path):
    saved = tiny_config(tmp_path, tmp_path / "run")
    longer = tiny_config(tmp_path, tmp_path / "run", steps=10, data={"workers": 1})
    merged = resume_config(saved, longer)
    assert merged.steps == 10 and merged.data.workers == 1 and merged.model == saved.model
    with pytest.raises(ConfigError, match=r"optimizer\.lr"):
        resume_config(saved, tiny_config(tmp_path, tmp_path / "run", optimizer={"lr": 0.5}))
    with pytest.raises(ConfigError, match="seed"):
        resume_config(saved, tiny_config(tmp_path, tmp_path / "run", seed=99))
