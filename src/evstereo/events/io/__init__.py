"""Event files: one reader (and writer where it makes sense) per format, behind a registry.

:func:`read` recognises a file by its content (HDF5 signature and its keys, the AEDAT4 magic,
the ``% evt`` / ``% format`` header of Prophesee ``.raw``, the npy magic, a zip holding event
arrays) and falls back to its extension. :func:`write` picks the format by name or by the
output's extension. docs/formats.md lists the formats and their options.

Examples:
    >>> import tempfile, pathlib
    >>> from evstereo.events import Events
    >>> ev = Events(x=[1, 2], y=[0, 1], t=[10, 2010], p=[1, -1], height=4, width=5)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "ev.h5"
    >>> write(ev, path)
    'dsec'
    >>> detect_format(path), read(path, t_start_us=1000).t.tolist()
    ('dsec', [2010])
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evstereo.errors import ConfigError, UnknownFormatError
from evstereo.fileio import check_output_path

from ..container import Events
from . import aedat4, dsec, event_utils, mvsec, numpy_arrays, prophesee, text
from ._common import PathLike, Probe
from ._guards import damage_as_format_error
from .dsec import DsecEventsFile, read_dsec, write_dsec, write_dsec_events
from .event_utils import read_event_utils, write_event_utils, write_event_utils_events
from .mvsec import read_mvsec
from .numpy_arrays import read_npy, read_npz, write_npy, write_npz
from .prophesee import read_evt2, read_evt3
from .text import read_text, write_text


@dataclass(frozen=True)
class EventFormat:
    """One file format in the registry.

    Attributes:
        name: the format's name (``format=`` argument, ``--format`` option).
        extensions: file name endings it claims, lower case with the dot.
        description: one line for listings.
        sniff: ``probe -> bool``, true when the content is this format.
        reader: ``(path, *, t_start_us, t_end_us, height, width, **options) -> Events``.
        writer: ``(events, path, **options) -> Path``, or None for read-only formats.
    """

    name: str
    extensions: tuple[str, ...]
    description: str
    sniff: Callable[[Probe], bool]
    reader: Callable[..., Events]
    writer: Callable[..., Path] | None = None


FORMATS: dict[str, EventFormat] = {
    f.name: f
    for f in (
        EventFormat(
            "dsec",
            (".h5", ".hdf5"),
            "DSEC HDF5 (events/{x,y,t,p}, t_offset, ms_to_idx)",
            dsec.sniff,
            read_dsec,
            write_dsec,
        ),
        EventFormat(
            "event_utils",
            (),
            "E2VID / event_utils HDF5 (events/{xs,ys,ts,ps}, ts in seconds)",
            event_utils.sniff,
            read_event_utils,
            write_event_utils,
        ),
        EventFormat(
            "mvsec",
            (),
            "MVSEC HDF5 (davis/{left,right}/events, rows [x, y, t s, p])",
            mvsec.sniff,
            read_mvsec,
        ),
        EventFormat("aedat4", (".aedat4",), "iniVation AEDAT4", aedat4.sniff, aedat4.read_aedat4),
        EventFormat("evt3", (".raw",), "Prophesee EVT3 .raw", prophesee.sniff_evt3, read_evt3),
        EventFormat("evt2", (".raw",), "Prophesee EVT2 .raw", prophesee.sniff_evt2, read_evt2),
        EventFormat(
            "npy",
            (".npy",),
            "NumPy structured array (x, y, t us, p)",
            numpy_arrays.sniff_npy,
            read_npy,
            write_npy,
        ),
        EventFormat(
            "npz",
            (".npz",),
            "NumPy archive (events structured array, height, width)",
            numpy_arrays.sniff_npz,
            read_npz,
            write_npz,
        ),
        EventFormat(
            "text",
            (".txt",),
            "text lines 't x y p' (t seconds), optional 'width height' first line",
            text.sniff,
            read_text,
            write_text,
        ),
    )
}
"""The registry, in sniffing order."""


def _known() -> str:
    return ", ".join(FORMATS)


def get_format(name: str) -> EventFormat:
    """The registered format called ``name``.

    Raises:
        UnknownFormatError: no such format (the message lists the known ones).
    """
    if name not in FORMATS:
        raise UnknownFormatError(f"unknown event format {name!r}; known formats: {_known()}")
    return FORMATS[name]


def _by_extension(path: Path, writable: bool) -> list[EventFormat]:
    suffix = path.suffix.lower()
    return [
        f
        for f in FORMATS.values()
        if suffix in f.extensions and (not writable or f.writer is not None)
    ]


def detect_format(path: PathLike) -> str:
    """The name of the format of the file at ``path``: by content first, then by extension.

    Raises:
        FormatError: the file is missing, or is HDF5 and cannot be opened (truncated, damaged).
        UnknownFormatError: neither content nor extension tells (the message lists the known
            formats), or the extension is shared by several formats.
    """
    with damage_as_format_error(path, "cannot read it to tell its format"):
        probe = Probe(path)
        try:
            for fmt in FORMATS.values():
                if fmt.sniff(probe):
                    return fmt.name
            is_hdf5 = probe.is_hdf5
        finally:
            probe.close()
    candidates = _by_extension(probe.path, writable=False)
    if is_hdf5 and candidates and candidates[0].name == "dsec":
        return "dsec"  # a .h5 in none of the known layouts: the DSEC reader names what is missing
    if len(candidates) == 1:
        return candidates[0].name
    if len(candidates) > 1:
        names = [f.name for f in candidates]
        raise UnknownFormatError(
            f"{path}: its content names no format and its extension {probe.path.suffix!r} "
            f"fits several ({', '.join(names)}); pass format= one of them"
        )
    raise UnknownFormatError(
        f"{path}: cannot tell its event format from its content or its extension "
        f"{probe.path.suffix!r}; known formats: {_known()} (pass format=)"
    )


def read(
    path: PathLike,
    *,
    format: str | None = None,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
    **format_options: Any,
) -> Events:
    """Read the events of ``path``, optionally only ``t_start_us <= t < t_end_us``.

    Args:
        path: the file.
        format: a registered format name; default :func:`detect_format`.
        t_start_us, t_end_us: window bounds in the file's microseconds (None = open).
        height, width: sensor size, overriding the file's own (needed for files that store
            none, such as ``.npy``; otherwise the smallest size holding every event is used).
        **format_options: passed to the format's reader (``camera`` for MVSEC, ``decoder``
            for AEDAT4 and EVT2/EVT3, ``chunk_bytes`` for text).

    Returns:
        Events: ``x``, ``y`` uint16, ``t`` int64 us, ``p`` int8 ±1, shape ``(E,)`` each.

    Raises:
        UnknownFormatError, FormatError, EventsError, MissingDependencyError.
    """
    fmt = get_format(format) if format is not None else get_format(detect_format(path))
    options = reader_options(fmt, format_options)
    with damage_as_format_error(path, f"cannot read it as {fmt.name}"):
        return fmt.reader(
            path, t_start_us=t_start_us, t_end_us=t_end_us, height=height, width=width, **options
        )


_COMMON_PARAMETERS = ("path", "t_start_us", "t_end_us", "height", "width")


def reader_options(fmt: EventFormat, options: dict[str, Any]) -> dict[str, Any]:
    """``options`` checked against the keyword options of ``fmt``'s reader; text values (from
    the command line) are converted to the type of the option's default.

    Raises:
        ConfigError: an option the reader does not take, or a value of the wrong type.
    """
    parameters = {
        name: p
        for name, p in inspect.signature(fmt.reader).parameters.items()
        if name not in _COMMON_PARAMETERS and p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    checked: dict[str, Any] = {}
    for key, value in options.items():
        if key not in parameters:
            known = ", ".join(parameters) or "none"
            raise ConfigError(f"the {fmt.name} reader has no option {key!r}; its options: {known}")
        default = parameters[key].default
        checked[key] = _converted(value, default, key) if isinstance(value, str) else value
    return checked


def _converted(text: str, default: Any, key: str) -> Any:
    if isinstance(default, bool):
        if text.lower() in ("1", "true", "yes", "on"):
            return True
        if text.lower() in ("0", "false", "no", "off"):
            return False
        raise ConfigError(f"option {key} takes true or false, got {text!r}")
    if isinstance(default, int):
        try:
            return int(text)
        except ValueError:
            raise ConfigError(f"option {key} takes a whole number, got {text!r}") from None
    if isinstance(default, float):
        try:
            return float(text)
        except ValueError:
            raise ConfigError(f"option {key} takes a number, got {text!r}") from None
    return text


def output_format(path: PathLike, format: str | None = None, default: str | None = None) -> str:
    """The writer's format: ``format`` if given, else by the extension of ``path``, else
    ``default``.

    Raises:
        UnknownFormatError: none applies, or the format has no writer.
    """
    if format is None:
        candidates = _by_extension(Path(path), writable=True)
        if candidates:
            format = candidates[0].name
        elif default is not None:
            format = default
        else:
            writable = [f.name for f in FORMATS.values() if f.writer is not None]
            raise UnknownFormatError(
                f"cannot tell which format to write {path} in from its extension "
                f"{Path(path).suffix!r}; writable formats: {', '.join(writable)} (pass format=)"
            )
    fmt = get_format(format)
    if fmt.writer is None:
        writable = [f.name for f in FORMATS.values() if f.writer is not None]
        raise UnknownFormatError(
            f"format {fmt.name!r} is read-only here; writable formats: {', '.join(writable)}"
        )
    return fmt.name


def write(events: Events, path: PathLike, *, format: str | None = None, **options: Any) -> str:
    """Write ``events`` to ``path`` (atomically) and return the format's name.

    Args:
        format: a writable format name; default from the extension (``.h5``/``.hdf5`` -> dsec,
            ``.txt`` -> text, ``.npy``, ``.npz``).
        **options: passed to the writer (``compression`` for dsec, ``time_unit`` for
            event_utils, ``header`` for text).
    """
    name = output_format(path, format)
    writer = FORMATS[name].writer
    assert writer is not None
    writer(events, path, **options)
    return name


def convert(
    source: PathLike,
    target: PathLike,
    *,
    format: str | None = None,
    in_format: str | None = None,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
    **read_options: Any,
) -> tuple[str, Events]:
    """Read ``source`` (any readable format) and write it to ``target``; return the output
    format's name and the events written. The output format is ``format``, else the one
    ``target``'s extension names, else ``dsec``."""
    name = output_format(target, format, default="dsec")
    check_output_path(target)
    events = read(
        source,
        format=in_format,
        t_start_us=t_start_us,
        t_end_us=t_end_us,
        height=height,
        width=width,
        **read_options,
    )
    write(events, target, format=name)
    return name, events


__all__ = [
    "FORMATS",
    "DsecEventsFile",
    "EventFormat",
    "convert",
    "detect_format",
    "get_format",
    "output_format",
    "read",
    "read_dsec",
    "read_event_utils",
    "read_evt2",
    "read_evt3",
    "read_mvsec",
    "read_npy",
    "read_npz",
    "read_text",
    "write",
    "write_dsec",
    "write_dsec_events",
    "write_event_utils",
    "write_event_utils_events",
    "write_npy",
    "write_npz",
    "write_text",
]
