"""Devices named by users are checked before any work."""

from __future__ import annotations

import pytest
import torch

from evstereo.devices import resolve_device
from evstereo.errors import ConfigError, DeviceError


def test_cpu_and_auto():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(torch.device("cpu")) == torch.device("cpu")
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected


@pytest.mark.parametrize("name", ["gpu", "cuda:x", "", "tpu:0"])
def test_unknown_names(name):
    with pytest.raises(DeviceError, match="unknown device"):
        resolve_device(name)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA GPU")
def test_cuda_without_a_gpu_is_a_config_error():
    with pytest.raises(ConfigError, match="torch sees no CUDA GPU here"):
        resolve_device("cuda")


def test_a_gpu_index_past_the_last():
    if not torch.cuda.is_available():
        with pytest.raises(DeviceError, match="no CUDA GPU"):
            resolve_device("cuda:7")
        return
    count = torch.cuda.device_count()
    with pytest.raises(DeviceError, match=f"has {count} CUDA GPU"):
        resolve_device(f"cuda:{count}")
    assert resolve_device("cuda:0") == torch.device("cuda", 0)
