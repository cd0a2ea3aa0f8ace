"""Compute devices named by users (``--device``, configs): checked before any work starts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from evstereo.errors import DeviceError


def resolve_device(device: Any = "cpu") -> Any:
    """The :class:`torch.device` named by ``device``, checked to be present.

    Args:
        device: ``"cpu"``, ``"cuda"``, ``"cuda:N"``, ``"mps"``, ``"auto"`` (CUDA when present,
            else CPU) or a :class:`torch.device`.

    Returns:
        torch.device.

    Raises:
        DeviceError: torch does not know the name, or the device is not on this machine (no
            CUDA GPU, an index past the GPUs there are, no MPS).

    Examples:
        >>> resolve_device("cpu")
        device(type='cpu')
        >>> resolve_device("gpu")
        Traceback (most recent call last):
        ...
        evstereo.errors.DeviceError: unknown device 'gpu'; use cpu, cuda, cuda:N, mps or auto
    """
    import torch

    if isinstance(device, str) and device.strip().lower() == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        resolved = torch.device(device.strip() if isinstance(device, str) else device)
    except (RuntimeError, TypeError, ValueError):
        raise DeviceError(
            f"unknown device {device!r}; use cpu, cuda, cuda:N, mps or auto"
        ) from None
    if resolved.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0:
            raise DeviceError(
                f"device {str(device)!r} was asked for but torch sees no CUDA GPU here "
                f"(torch {torch.__version__}, CUDA build: {torch.version.cuda or 'none'}); "
                "use --device cpu"
            )
        if resolved.index is not None and resolved.index >= count:
            raise DeviceError(
                f"device {str(device)!r} was asked for but this machine has {count} CUDA "
                f"GPU(s), cuda:0 to cuda:{count - 1}"
            )
    elif resolved.type == "mps":
        if not torch.backends.mps.is_available():
            raise DeviceError(f"device {str(device)!r} was asked for but MPS is not available")
    elif resolved.type != "cpu":
        raise DeviceError(f"device {str(device)!r} is not supported; use cpu, cuda, cuda:N or mps")
    return resolved


def cpu_bfloat16_units() -> str:
    """The bfloat16 units of this CPU, from ``/proc/cpuinfo``'s flags (Linux): ``"AVX-512 BF16
    + AMX"``, ``"none (bfloat16 is emulated and slow)"``, or ``"unknown"`` elsewhere.

    ``--precision bfloat16`` is fast only with one of them.
    """
    try:
        flags = Path("/proc/cpuinfo").read_text().split("flags", 2)[1].split("\n", 1)[0].split()
    except (OSError, IndexError):
        return "unknown"
    units = [
        name
        for flag, name in (("avx512_bf16", "AVX-512 BF16"), ("amx_bf16", "AMX"))
        if flag in flags
    ]
    return " + ".join(units) or "none (bfloat16 is emulated and slow)"
