"""Prophesee ``.raw`` files in the EVT2 and EVT3 encodings, decoded by a package from PyPI.

A ``.raw`` file starts with text header lines beginning with ``%``: ``% evt 3.0`` (older
firmware) or ``% format EVT3;height=720;width=1280`` (newer) name the encoding. The sensor size
comes from ``% format``, ``% geometry WxH``, or the sensor generation named by
``% sensor_generation`` / ``% plugin_name`` (Gen3: 480x640, Gen4 and IMX636: 720x1280).

Decoders (``decoder=`` option), tried in this order by ``"auto"``: ``faery`` (LGPL-3.0),
``evlib`` (MIT; importing it takes over ten seconds, as it loads torch), ``expelliarmus``
(GPL-2.0). They agree on EVT2; on EVT3 they differ in how they
read a TIME_LOW word smaller than the one before it without a TIME_HIGH between (see
docs/formats.md): evlib follows the encoding's definition (the low 12 bits are replaced),
expelliarmus counts a wrap of the 12-bit counter, faery keeps the larger value.

After the header the data are words of 4 bytes (EVT2) or 2 bytes (EVT3). A file whose data end
inside a word (a recording cut short) is read up to its last whole word, with one
:class:`~evstereo.errors.TruncatedFileWarning` giving the bytes left undecoded; a file cut at a
word boundary cannot be told from a whole one. Words a decoder refuses (damaged data, events
outside the header's sensor size) raise :class:`~evstereo.errors.FormatError`.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from evstereo.errors import EventsError, FormatError, MissingDependencyError

from ..container import Events
from ._common import PathLike, Probe, check_window, import_optional, sensor_size, window
from ._guards import damage_as_format_error, times_us, warn_truncated

Arrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # t (us), x, y, p (0/1 or ±1)
GENERATION_SIZES = {"3": (480, 640), "31": (480, 640), "4": (720, 1280), "41": (720, 1280)}
SENSOR_SIZES = {"imx636": (720, 1280), "imx646": (720, 1280)}
WORD_BYTES = {"evt2": 4, "evt3": 2}


def _header_lines(path: PathLike) -> tuple[dict[str, str], int]:
    """``({key: value}, bytes of the header)`` of a ``.raw`` file."""
    header: dict[str, str] = {}
    length = 0
    with open(path, "rb") as fh:
        while True:
            line = fh.readline(4096)
            if not line.startswith(b"%"):
                break
            length += len(line)
            text = line[1:].decode("latin-1").strip()
            if text == "end":
                break
            key, _, value = text.partition(" ")
            header[key.lower()] = value.strip()
    return header, length


def read_header(path: PathLike) -> dict[str, str]:
    """The ``% key value`` header lines of a ``.raw`` file (empty when it has none)."""
    return _header_lines(path)[0]


def encoding(header: dict[str, str]) -> str | None:
    """``"evt2"``, ``"evt3"`` or None, from ``% evt 2.0`` or ``% format EVT3;...``."""
    fmt = header.get("format", "").split(";")[0].strip().upper()
    if fmt in ("EVT2", "EVT3", "EVT21"):
        return fmt.lower()
    version = header.get("evt", "")
    if version.startswith("2"):
        return "evt2"
    if version.startswith("3"):
        return "evt3"
    return None


def _whole_number(value: str, field: str, where: object) -> int:
    if not value.strip().isdigit():
        raise FormatError(
            f"{where}: the header's {field}={value!r} is not a whole number: the header is damaged"
        )
    return int(value)


def header_sensor_size(header: dict[str, str], where: object = "header") -> tuple[int, int] | None:
    """``(height, width)`` named by the header, or None.

    Raises:
        FormatError: ``% format`` gives a height or width that is not a whole number.
    """
    fields = dict(
        part.split("=", 1) for part in header.get("format", "").split(";")[1:] if "=" in part
    )
    if "height" in fields and "width" in fields:
        return (
            _whole_number(fields["height"], "height", where),
            _whole_number(fields["width"], "width", where),
        )
    geometry = re.fullmatch(r"(\d+)x(\d+)", header.get("geometry", ""))
    if geometry:
        return int(geometry.group(2)), int(geometry.group(1))
    generation = header.get("sensor_generation", "").replace(".", "")
    if generation in GENERATION_SIZES:
        return GENERATION_SIZES[generation]
    plugin = header.get("plugin_name", "").lower()
    for name, size in SENSOR_SIZES.items():
        if name in plugin:
            return size
    gen = re.search(r"gen(\d+)", plugin)
    if gen and gen.group(1) in GENERATION_SIZES:
        return GENERATION_SIZES[gen.group(1)]
    return None


def _sniffer(name: str) -> Callable[[Probe], bool]:
    def sniff(probe: Probe) -> bool:
        if not probe.head.startswith(b"%"):
            return False
        return encoding(read_header(probe.path)) == name

    sniff.__doc__ = f"True for a .raw file whose header names {name.upper()}."
    return sniff


sniff_evt2 = _sniffer("evt2")
sniff_evt3 = _sniffer("evt3")


def _decode_evlib(path: Path, enc: str) -> Arrays:
    evlib = import_optional("evlib", "evlib", f"reading Prophesee {enc.upper()} files")
    frame = evlib.load_events(str(path)).collect()
    t = frame["t"].to_numpy().astype("timedelta64[us]").astype(np.int64)
    return t, frame["x"].to_numpy(), frame["y"].to_numpy(), frame["polarity"].to_numpy()


def _decode_faery(path: Path, enc: str) -> Arrays:
    faery = import_optional("faery", "faery", f"reading Prophesee {enc.upper()} files")
    chunks = list(faery.events_stream_from_file(path, version_fallback=enc))
    if not chunks:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, empty
    a = np.concatenate(chunks)
    return a["t"].astype(np.int64), a["x"], a["y"], a["on"].astype(np.int8)


def _decode_expelliarmus(path: Path, enc: str) -> Arrays:
    module = import_optional(
        "expelliarmus", "expelliarmus", f"reading Prophesee {enc.upper()} files"
    )
    a = module.Wizard(encoding=enc).read(str(path))
    return a["t"].astype(np.int64), a["x"], a["y"], a["p"]


DECODERS: dict[str, tuple[str, Callable[[Path, str], Arrays]]] = {
    "faery": ("faery", _decode_faery),
    "evlib": ("evlib", _decode_evlib),
    "expelliarmus": ("expelliarmus", _decode_expelliarmus),
}
"""Decoder name -> (PyPI package, function (path, encoding) -> (t us, x, y, p)), ``auto`` order."""


def _run(name: str, path: Path, enc: str) -> Arrays:
    what = f"the {name} decoder cannot read it as {enc.upper()}"
    try:
        with damage_as_format_error(path, what):
            return DECODERS[name][1](path, enc)
    except FormatError as exc:
        if "overflow" in str(exc):
            raise FormatError(
                f"{exc} (an event lies outside the sensor: the data are damaged or the "
                "header's sensor size is wrong)"
            ) from exc.__cause__
        raise


def decode(path: Path, enc: str, decoder: str) -> Arrays:
    """Raw arrays from one decoder (or the first installed one for ``"auto"``).

    Raises:
        FormatError: the decoder cannot read the file (its message follows the file's name).
        MissingDependencyError: the decoder (for ``"auto"``: every decoder) is not installed.
    """
    if decoder == "auto":
        for name in DECODERS:
            try:
                return _run(name, path, enc)
            except MissingDependencyError:
                continue
        raise MissingDependencyError(
            "faery", extra="formats", feature=f"reading Prophesee {enc.upper()} files"
        )
    if decoder not in DECODERS:
        raise FormatError(
            f"Prophesee decoder must be 'auto' or one of {list(DECODERS)}, got {decoder!r}"
        )
    return _run(decoder, path, enc)


def _reader(enc: str) -> Callable[..., Events]:
    def read_raw(
        path: PathLike,
        *,
        t_start_us: int | None = None,
        t_end_us: int | None = None,
        height: int | None = None,
        width: int | None = None,
        decoder: str = "auto",
    ) -> Events:
        check_window(t_start_us, t_end_us)
        path = Path(path)
        if not path.is_file():
            raise FormatError(f"no such file: {path}")
        header, header_bytes = _header_lines(path)
        found = encoding(header)
        if found is not None and found != enc:
            raise FormatError(f"{path} is {found.upper()} by its header, not {enc.upper()}")
        size = header_sensor_size(header, path)
        if size is None and height is None:
            raise FormatError(
                f"{path}: its header names no sensor size (no '% format', '% geometry' or "
                "known sensor generation); pass height= and width="
            )
        t, x, y, p = decode(path, enc, decoder)
        partial = (path.stat().st_size - header_bytes) % WORD_BYTES[enc]
        if partial:
            warn_truncated(path, partial, f"its data end inside a {WORD_BYTES[enc]}-byte word")
        h, w = sensor_size(height, width, size, x, y)
        try:
            t = times_us(t, path)
            events = Events(
                x=x, y=y, t=t, p=(np.asarray(p) > 0).astype(np.uint8), height=h, width=w
            )
        except EventsError as exc:
            raise FormatError(f"{path} decoded to invalid events ({decoder}): {exc}") from exc
        return window(events, t_start_us, t_end_us)

    read_raw.__name__ = f"read_{enc}"
    read_raw.__doc__ = (
        f"Read a Prophesee {enc.upper()} ``.raw`` file; times in microseconds from the "
        "sensor's clock.\n\n        Raises:\n            MissingDependencyError: no decoder "
        "(or not the requested one) is installed.\n"
    )
    return read_raw


read_evt2 = _reader("evt2")
read_evt3 = _reader("evt3")
