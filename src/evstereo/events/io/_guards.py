"""Guards the format modules share against damaged files: times that cannot be microseconds,
failures of third-party decoders, and the warning for a file that ends inside a record.

Every reader goes through these so that a damaged file gives a :class:`FormatError` naming the
file and what is wrong, never a decoder's own exception or a silently wrong time.
"""

from __future__ import annotations

import contextlib
import tokenize
import warnings
import zipfile
import zlib
from collections.abc import Iterator
from typing import Any

import numpy as np

from evstereo.errors import EvStereoError, FormatError, TruncatedFileWarning

INT64_MAX = int(np.iinfo(np.int64).max)
INT64_MIN = int(np.iinfo(np.int64).min)
MAX_ABS_TIME_US = float(2**62)
"""Times past this (about 146,000 years) are refused: they are damage, not a recording, and
their int64 sums could overflow."""

DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    OSError,
    RuntimeError,
    AttributeError,  # h5py: a damaged object that is not the kind its name says
    ValueError,
    TypeError,
    KeyError,
    IndexError,
    EOFError,
    OverflowError,
    MemoryError,
    UnicodeDecodeError,
    SyntaxError,  # numpy parses the .npy header dict with ast
    tokenize.TokenError,
    zipfile.BadZipFile,
    zlib.error,
)
"""What decoders (h5py, numpy, zipfile, the Rust and C++ event decoders) raise on bad bytes."""


def _is_rust_panic(exc: BaseException) -> bool:
    """pyo3's PanicException derives from BaseException, not Exception."""
    return type(exc).__name__ == "PanicException"


@contextlib.contextmanager
def damage_as_format_error(path: Any, what: str) -> Iterator[None]:
    """Turn a decoder's failure inside the block into ``FormatError("{path}: {what}: ...")``;
    the project's own errors pass through unchanged."""
    try:
        yield
    except EvStereoError:
        raise
    except DAMAGE_ERRORS as exc:
        raise FormatError(f"{path}: {what}: {_describe(exc)}") from exc
    except BaseException as exc:
        if _is_rust_panic(exc):
            raise FormatError(f"{path}: {what}: the decoder panicked: {exc}") from exc
        raise


def _describe(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text if len(text) <= 300 else text[:300] + "..."


def times_us(values: Any, where: Any, *, unit_us: float = 1.0, name: str = "t") -> np.ndarray:
    """Event times as int64 microseconds, refusing what cannot be one.

    Args:
        values: times, shape ``(E,)``, numeric (integers or floats).
        where: the file (for messages).
        unit_us: microseconds per unit of ``values`` (1e6 for seconds).
        name: the field's name in the file, for messages.

    Returns:
        int64 microseconds, shape ``(E,)`` (floats rounded to the nearest microsecond).

    Raises:
        FormatError: a time is not a number, NaN or infinite, or outside +-2**62 us.
    """
    array = np.asarray(values)
    if array.size and array.dtype.kind not in "iuf":
        raise FormatError(f"{where}: the times ({name}) must be numbers, got dtype {array.dtype}")
    if array.size == 0:
        return np.zeros(array.shape, dtype=np.int64)
    if array.dtype.kind == "f" or unit_us != 1.0:
        scaled = array.astype(np.float64) * unit_us
        bad = ~np.isfinite(scaled) | (np.abs(scaled) > MAX_ABS_TIME_US)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise FormatError(
                f"{where}: time {name}[{k}] = {array.reshape(-1)[k].item()!r} is "
                f"{'not finite' if not np.isfinite(scaled.reshape(-1)[k]) else 'out of range'}"
                f" (times must be finite and within +-{MAX_ABS_TIME_US:.3g} us); the file is "
                "damaged or its time unit is wrong"
            )
        return np.rint(scaled).astype(np.int64)
    if array.dtype.kind == "u" and array.dtype.itemsize >= 8 and int(array.max()) > INT64_MAX:
        k = int(np.argmax(array > INT64_MAX))
        raise FormatError(
            f"{where}: time {name}[{k}] = {int(array.reshape(-1)[k])} us does not fit int64 "
            "microseconds; the file is damaged"
        )
    return array.astype(np.int64)


def warn_truncated(path: Any, undecoded_bytes: int, detail: str) -> None:
    """One :class:`TruncatedFileWarning` for ``path``: what is whole was read, ``undecoded_bytes``
    at its end were not."""
    warnings.warn(
        TruncatedFileWarning(
            f"{path} is truncated ({detail}): read the events that are whole, "
            f"{undecoded_bytes} byte(s) at its end left undecoded",
            path=str(path),
            undecoded_bytes=int(undecoded_bytes),
        ),
        stacklevel=3,
    )
