"""Multi-process training with DDP on the CPU (gloo): two forked processes calling
:func:`train` (fast), and ``torchrun --nproc_per_node 2`` through the CLI (slow: two fresh
interpreters import torch and torchvision)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp
import yaml

from evstereo.config import to_dict
from evstereo.runs.logging import read_metrics
from evstereo.train import (
    TrainConfig,
    checkpoint_path,
    load_checkpoint,
    load_stereo_weights,
    stereo_steps,
    train,
)
from tests.train.train_helpers import tiny_config, tiny_model

pytestmark = [
    pytest.mark.usefixtures("one_thread"),
    pytest.mark.skipif(not torch.distributed.is_available(), reason="torch.distributed is absent"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, world: int, port: int, config: TrainConfig, out: Path) -> None:
    os.environ.update(
        {
            "RANK": str(rank),
            "LOCAL_RANK": str(rank),
            "WORLD_SIZE": str(world),
            "MASTER_ADDR": "127.0.0.1",
            "MASTER_PORT": str(port),
        }
    )
    seen: list[list[str]] = []
    name = "supervised_step" if config.mode == "supervised" else "self_supervised_step"
    real = getattr(stereo_steps, name)

    def spy(net, left, right, batch, *args, **kwargs):
        names = zip(batch["sequence"], batch["frame_index"].tolist(), strict=True)
        seen.append([f"{s}/{k}" for s, k in names])
        return real(net, left, right, batch, *args, **kwargs)

    setattr(stereo_steps, name, spy)  # in this forked process only
    result = train(config)
    checksum = float(sum(p.detach().double().sum() for p in result.net.parameters()))
    (out / f"rank{rank}.json").write_text(json.dumps({"checksum": checksum, "seen": seen}))


@pytest.mark.skipif("fork" not in mp.get_all_start_methods(), reason="needs the fork start method")
@pytest.mark.parametrize("mode", ["supervised", "self_supervised", "joint"])
def test_two_forked_processes_train_one_model(tiny_data, tmp_path, mode):
    """``joint`` also trains FireNet, outside DDP: the replicas check at every checkpoint
    fails the run unless its gradients are all-reduced too."""
    changes = {"steps": 2, "checkpoint_every": 1}
    data = {"crop": None, "right_input": "gray"}
    if mode != "supervised":  # all four terms in step 2: six passes through DDP
        right = ("voxel", 5) if mode == "self_supervised" else ("recon", 1)
        changes.update(
            mode="self_supervised",
            model=tiny_model(*right, feature_sharing="modality_specific"),
            loss={"ramp_start_step": 1},
        )
        data["right_input"] = right[0]
        if mode == "joint":
            data.update(recon="firenet", recon_trainable=True)
    cfg = tiny_config(tiny_data, tmp_path / "run", data=data, **changes)
    mp.start_processes(
        _worker,
        args=(2, _free_port(), cfg, tmp_path),
        nprocs=2,
        join=True,
        start_method="fork",
    )
    ranks = [json.loads((tmp_path / f"rank{r}.json").read_text()) for r in range(2)]
    assert ranks[0]["checksum"] == ranks[1]["checksum"]  # gradients were all-reduced
    for step in range(2):  # each rank trained on its own shard
        assert set(ranks[0]["seen"][step]).isdisjoint(ranks[1]["seen"][step])
    records = read_metrics(cfg.run_dir() / "metrics.jsonl")
    assert [r["step"] for r in records] == [1, 2]  # rank 0 logs alone
    state = load_checkpoint(checkpoint_path(cfg.run_dir()))
    assert state["sampler"]["world_size"] == 2 and len(state["rng"]) == 2
    net = load_stereo_weights(cfg.run_dir() / "model.safetensors")
    saved = float(sum(p.detach().double().sum() for p in net.parameters()))
    assert saved == ranks[0]["checksum"]


@pytest.mark.slow
def test_torchrun_cli_two_processes(tiny_data, tmp_path):
    run = tmp_path / "run"
    cfg = tiny_config(tiny_data, run, steps=2, checkpoint_every=1)
    path = tmp_path / "ddp.yaml"
    path.write_text(yaml.safe_dump(to_dict(cfg)), encoding="utf-8")
    env = {**os.environ, "EVSTEREO_NO_PROGRESS": "1", "OMP_NUM_THREADS": "1"}
    command = [
        sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
        "-m", "evstereo.train", "--config", str(path), "--out", str(run),
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.count("2 steps") == 2  # both ranks finish; files come from rank 0
    assert [r["step"] for r in read_metrics(run / "metrics.jsonl")] == [1, 2]
    state = load_checkpoint(checkpoint_path(run))
    assert state["step"] == 2 and state["sampler"]["world_size"] == 2
    net = load_stereo_weights(run / "model.safetensors")
    for key, value in net.state_dict().items():
        assert torch.equal(value, state["model"][key]), key
