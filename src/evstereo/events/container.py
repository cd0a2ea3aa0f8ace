"""The :class:`Events` container: events as a structure of arrays.

Layout (``docs/conventions.md``): ``x``, ``y`` uint16 pixel coordinates, ``t`` int64 microseconds,
``p`` int8 in {-1, +1}, sorted by ``t``, together with the sensor's ``height`` and ``width``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from evstereo.errors import EmptyWindowError, EventsError

STRUCTURED_DTYPE = np.dtype([("x", "<u2"), ("y", "<u2"), ("t", "<i8"), ("p", "i1")])
"""The structured dtype that :meth:`Events.to_structured` produces (fields ``x, y, t, p``)."""


def _as_int_array(values: object, name: str) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 1:
        raise EventsError(f"events.{name} must be one-dimensional, got shape {array.shape}")
    if array.size and array.dtype.kind == "f":
        if not np.all(np.isfinite(array)):
            raise EventsError(f"events.{name} holds NaN or infinite values")
        if np.any(array != np.round(array)):
            raise EventsError(
                f"events.{name} holds non-integer values; round them first "
                "(event coordinates are integer pixels, times integer microseconds)"
            )
    elif array.size and array.dtype.kind not in "iub":
        raise EventsError(f"events.{name} must be numeric, got dtype {array.dtype}")
    return array


@dataclass(frozen=True, eq=False)
class Events:
    """A time-sorted stream of events from one sensor.

    Args:
        x: column of each event, shape ``(E,)``, values in ``[0, width)``; stored as uint16.
        y: row of each event, shape ``(E,)``, values in ``[0, height)``; stored as uint16.
        t: timestamp in microseconds, shape ``(E,)``, non-decreasing; stored as int64.
        p: polarity, shape ``(E,)``, values in {-1, +1} (or {0, 1}, mapped 0 -> -1 when
            ``p`` is boolean or unsigned); stored as int8.
        height: sensor rows.
        width: sensor columns.

    Raises:
        EventsError: lengths differ, times are not sorted, a coordinate is outside the
            sensor, or a polarity is not one of the accepted values.

    Arrays that already have the stored dtypes are kept without a copy.

    Examples:
        >>> ev = Events(x=[1, 2], y=[0, 1], t=[10, 20], p=[1, -1], height=4, width=5)
        >>> len(ev), ev.duration_us
        (2, 10)
    """

    x: np.ndarray
    y: np.ndarray
    t: np.ndarray
    p: np.ndarray
    height: int
    width: int

    def __post_init__(self) -> None:
        height, width = int(self.height), int(self.width)
        if height <= 0 or width <= 0 or height > 65535 or width > 65535:
            raise EventsError(
                f"sensor size must be in 1..65535, got height={height}, width={width}"
            )
        x = _as_int_array(self.x, "x")
        y = _as_int_array(self.y, "y")
        t = _as_int_array(self.t, "t")
        p = _as_int_array(self.p, "p")
        n = len(x)
        if not (len(y) == len(t) == len(p) == n):
            raise EventsError(
                f"x, y, t, p must have one length, got {len(x)}, {len(y)}, {len(t)}, {len(p)}"
            )
        if n:
            for name, values, limit in (("x", x, width), ("y", y, height)):
                low, high = values.min(), values.max()
                if low < 0 or high >= limit:
                    raise EventsError(
                        f"events.{name} must lie in [0, {limit}) for a {height}x{width} sensor, "
                        f"got values in [{low}, {high}]"
                    )
            if np.any(t[1:] < t[:-1]):
                first = int(np.argmax(t[1:] < t[:-1]))
                raise EventsError(
                    f"event times must be sorted (non-decreasing): t[{first}]={t[first]} > "
                    f"t[{first + 1}]={t[first + 1]}; sort them with np.argsort(t, kind='stable')"
                )
            p = _normalise_polarity(p)
        object.__setattr__(self, "x", x.astype(np.uint16, copy=False))
        object.__setattr__(self, "y", y.astype(np.uint16, copy=False))
        object.__setattr__(self, "t", t.astype(np.int64, copy=False))
        object.__setattr__(self, "p", p.astype(np.int8, copy=False))
        object.__setattr__(self, "height", height)
        object.__setattr__(self, "width", width)

    # --- construction -------------------------------------------------------------------

    @classmethod
    def empty(cls, height: int, width: int) -> Events:
        """No events on a ``height`` x ``width`` sensor."""
        zero = np.zeros(0, dtype=np.int64)
        return cls(x=zero, y=zero, t=zero, p=zero, height=height, width=width)

    @classmethod
    def from_structured(cls, array: np.ndarray, height: int, width: int) -> Events:
        """Events from a structured array with fields ``x, y, t, p`` (tonic, expelliarmus,
        faery, Metavision use this layout; ``t`` in microseconds, ``p`` 0/1 or -1/+1).

        Raises:
            EventsError: a field is missing.
        """
        names = array.dtype.names or ()
        missing = [f for f in ("x", "y", "t", "p") if f not in names]
        if missing:
            raise EventsError(
                f"a structured event array needs fields x, y, t, p; missing {missing} "
                f"(it has {list(names)})"
            )
        return cls(
            x=array["x"], y=array["y"], t=array["t"], p=array["p"], height=height, width=width
        )

    @staticmethod
    def concatenate(parts: Sequence[Events]) -> Events:
        """Join streams of one sensor, in order; the result must still be sorted by time.

        Raises:
            EventsError: no parts, sensor sizes differ, or the parts overlap in time.
        """
        if not parts:
            raise EventsError("concatenate needs at least one Events")
        height, width = parts[0].height, parts[0].width
        for part in parts[1:]:
            if (part.height, part.width) != (height, width):
                raise EventsError(
                    f"cannot concatenate events of a {height}x{width} sensor with "
                    f"{part.height}x{part.width}"
                )
        return Events(
            x=np.concatenate([e.x for e in parts]),
            y=np.concatenate([e.y for e in parts]),
            t=np.concatenate([e.t for e in parts]),
            p=np.concatenate([e.p for e in parts]),
            height=height,
            width=width,
        )

    # --- views -----------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, index: slice) -> Events:
        """A contiguous slice of the stream (a view, no copy)."""
        if not isinstance(index, slice) or index.step not in (None, 1):
            raise EventsError(
                "Events supports contiguous slices only (ev[a:b]); use select(mask) for masks"
            )
        return self._view(index)

    def _view(self, index: slice) -> Events:
        return _trusted(
            self.x[index], self.y[index], self.t[index], self.p[index], self.height, self.width
        )

    def select(self, mask: np.ndarray) -> Events:
        """The events where the boolean ``mask`` of shape ``(E,)`` is true (a copy)."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != self.t.shape:
            raise EventsError(f"mask must have shape {self.t.shape}, got {mask.shape}")
        return _trusted(
            self.x[mask], self.y[mask], self.t[mask], self.p[mask], self.height, self.width
        )

    def index_range(self, t_start_us: int, t_end_us: int) -> tuple[int, int]:
        """Indices ``(i, j)`` such that ``ev[i:j]`` holds the events with
        ``t_start_us <= t < t_end_us`` (binary search)."""
        i = int(np.searchsorted(self.t, t_start_us, side="left"))
        j = int(np.searchsorted(self.t, t_end_us, side="left"))
        return i, max(i, j)

    def window(self, t_start_us: int, t_end_us: int, *, allow_empty: bool = True) -> Events:
        """The events with ``t_start_us <= t < t_end_us``, a view found by binary search.

        Raises:
            EventsError: ``t_end_us < t_start_us``.
            EmptyWindowError: the window holds no events and ``allow_empty`` is false.
        """
        if t_end_us < t_start_us:
            raise EventsError(f"window end {t_end_us} us is before its start {t_start_us} us")
        i, j = self.index_range(t_start_us, t_end_us)
        if j == i and not allow_empty:
            raise EmptyWindowError(
                f"no events in [{t_start_us}, {t_end_us}) us; the stream covers "
                f"{self.describe_span()}"
            )
        return self._view(slice(i, j))

    def shifted(self, dt_us: int) -> Events:
        """The same events with ``dt_us`` added to every timestamp."""
        return _trusted(self.x, self.y, self.t + int(dt_us), self.p, self.height, self.width)

    # --- facts -------------------------------------------------------------------------

    @property
    def t_start_us(self) -> int:
        """Time of the first event (raises EmptyWindowError when there are none)."""
        self._require_events("t_start_us")
        return int(self.t[0])

    @property
    def t_end_us(self) -> int:
        """Time of the last event (raises EmptyWindowError when there are none)."""
        self._require_events("t_end_us")
        return int(self.t[-1])

    @property
    def duration_us(self) -> int:
        """Time between the first and the last event; 0 for fewer than two events."""
        return int(self.t[-1] - self.t[0]) if len(self) > 1 else 0

    @property
    def sensor_size(self) -> tuple[int, int]:
        """``(height, width)``."""
        return self.height, self.width

    def describe_span(self) -> str:
        if not len(self):
            return "no events"
        return f"[{self.t[0]}, {self.t[-1]}] us ({len(self)} events)"

    def _require_events(self, what: str) -> None:
        if not len(self):
            raise EmptyWindowError(f"{what} of an empty event stream")

    # --- conversions ---------------------------------------------------------------------

    def to_structured(self, polarity: str = "signed") -> np.ndarray:
        """A structured array with fields ``x, y, t, p`` (:data:`STRUCTURED_DTYPE`).

        Args:
            polarity: ``"signed"`` keeps -1/+1 (int8); ``"binary"`` writes 0/1 (uint8), the
                convention of tonic, expelliarmus and Metavision.
        """
        if polarity not in ("signed", "binary"):
            raise ValueError(f"polarity must be 'signed' or 'binary', got {polarity!r}")
        dtype = STRUCTURED_DTYPE
        p = self.p
        if polarity == "binary":
            dtype = np.dtype([("x", "<u2"), ("y", "<u2"), ("t", "<i8"), ("p", "u1")])
            p = (self.p > 0).astype(np.uint8)
        out = np.empty(len(self), dtype=dtype)
        out["x"], out["y"], out["t"], out["p"] = self.x, self.y, self.t, p
        return out

    def equals(self, other: Events) -> bool:
        """True when both streams hold the same events on the same sensor."""
        return (
            self.sensor_size == other.sensor_size
            and len(self) == len(other)
            and all(
                np.array_equal(getattr(self, f), getattr(other, f)) for f in ("x", "y", "t", "p")
            )
        )

    def __repr__(self) -> str:
        return f"Events({len(self)} events, {self.height}x{self.width}, {self.describe_span()})"


def _normalise_polarity(p: np.ndarray) -> np.ndarray:
    """Map {0, 1} (bool or unsigned) to {-1, +1}; accept {-1, +1} as it is."""
    if p.dtype == bool or p.dtype.kind == "u":
        values = p.astype(np.int8)
        if values.size and values.max() > 1:
            raise EventsError(f"unsigned polarity must be 0 or 1, got values up to {values.max()}")
        return (2 * values - 1).astype(np.int8)
    bad = (p != 1) & (p != -1)
    if np.any(bad):
        unique = np.unique(p)
        if np.all(np.isin(unique, (0, 1))):
            return (2 * p.astype(np.int8) - 1).astype(np.int8)
        raise EventsError(f"polarity must be -1/+1 (or 0/1), got values {unique[:6].tolist()}")
    return p


def _trusted(x, y, t, p, height: int, width: int) -> Events:
    """An Events from arrays already known to be valid, skipping the checks (internal)."""
    ev = object.__new__(Events)
    for name, value in (
        ("x", x),
        ("y", y),
        ("t", t),
        ("p", p),
        ("height", height),
        ("width", width),
    ):
        object.__setattr__(ev, name, value)
    return ev
