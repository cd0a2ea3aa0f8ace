"""What a killed run leaves behind: stale checkpoint temporaries are removed at the next save,
and a resumed run's TensorBoard log holds each step once."""

from __future__ import annotations

import time

import pytest
import torch

from evstereo.runs.checkpoint import load_checkpoint, save_checkpoint
from evstereo.runs.logging import MetricsLogger

STATE = {
    "step": 3,
    "model": {"w": torch.zeros(2)},
    "optimizer": {},
    "scheduler": {},
    "rng": {},
    "sampler": {},
    "config": {},
}


def test_stale_part_files_are_removed_at_the_next_checkpoint(tmp_path):
    stale = [tmp_path / ".checkpoint.pt.k1ll3d.part", tmp_path / ".checkpoint.pt.x.part"]
    for path in stale:
        path.write_bytes(b"")  # what a kill during torch.save leaves
    unrelated = tmp_path / ".model.safetensors.abc.part"
    unrelated.write_bytes(b"")
    save_checkpoint(tmp_path / "checkpoint.pt", STATE)
    assert not any(p.exists() for p in stale)
    assert unrelated.exists()  # another file's temporary is not the checkpoint's business
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".model.safetensors.abc.part",
        "checkpoint.pt",
    ]
    assert load_checkpoint(tmp_path / "checkpoint.pt")["step"] == 3


def _scalar_steps(folder) -> list[int]:
    accumulator = pytest.importorskip(
        "tensorboard.backend.event_processing.event_accumulator"
    ).EventAccumulator(str(folder))
    accumulator.Reload()
    return [event.step for event in accumulator.Scalars("train/loss")]


def _next_second() -> None:
    """TensorBoard reads event files in name order and the name starts with the second the
    writer opened: a resumed run opens its file in a later second than the killed one."""
    time.sleep(1.05 - time.time() % 1)


def _log(run, tb, steps, resume_step=None) -> None:
    _next_second()
    logger = MetricsLogger(run, tensorboard_dir=tb, resume_step=resume_step)
    assert logger.tensorboard
    for step in steps:
        logger.log(step, "train", {"loss": float(step)})
    logger.close()


def test_a_resumed_run_logs_each_tensorboard_step_once(tmp_path):
    pytest.importorskip("tensorboard")
    run, tb = tmp_path / "run", tmp_path / "run" / "tb"
    _log(run, tb, range(1, 11))  # killed after step 10; its checkpoint was taken at step 5
    _log(run, tb, range(6, 9), resume_step=5)
    assert _scalar_steps(tb) == [1, 2, 3, 4, 5, 6, 7, 8]


def test_without_the_resume_step_the_steps_would_be_doubled(tmp_path):
    """The check above can fail: the same two sessions without the purge show steps twice."""
    pytest.importorskip("tensorboard")
    run, tb = tmp_path / "run", tmp_path / "run" / "tb"
    _log(run, tb, range(1, 11))
    _log(run, tb, range(6, 9))
    steps = _scalar_steps(tb)
    assert len(steps) == 13 and steps.count(6) == 2


@pytest.mark.usefixtures("one_thread")
def test_a_killed_and_resumed_training_run_logs_each_step_once(tiny_data, tmp_path, monkeypatch):
    """Through the training loop: killed in step 4 (steps 1-3 logged, checkpoint at 2), then
    resumed; TensorBoard shows steps 1-4 once each, and the kill's temporary is gone."""
    pytest.importorskip("tensorboard")
    from evstereo.train import stereo_steps, train
    from tests.train.train_helpers import tiny_config

    cfg = tiny_config(tiny_data, tmp_path / "run", tensorboard=True)
    real_step, calls = stereo_steps.supervised_step, {"n": 0}

    def dying(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt  # stands for the process dying mid-run
        return real_step(*args, **kwargs)

    with monkeypatch.context() as m:
        m.setattr(stereo_steps, "supervised_step", dying)
        with pytest.raises(KeyboardInterrupt):
            train(cfg)
    run_dir = cfg.run_dir()
    (run_dir / ".checkpoint.pt.killed.part").write_bytes(b"")  # as a kill during a save leaves
    _next_second()
    result = train(cfg)
    assert result.resumed_from == 2
    assert not (run_dir / ".checkpoint.pt.killed.part").exists()
    accumulator = pytest.importorskip(
        "tensorboard.backend.event_processing.event_accumulator"
    ).EventAccumulator(str(run_dir / "tensorboard"))
    accumulator.Reload()
    tags = [tag for tag in accumulator.Tags()["scalars"] if tag.startswith("train/")]
    assert tags
    for tag in tags:
        assert [event.step for event in accumulator.Scalars(tag)] == [1, 2, 3, 4], tag
