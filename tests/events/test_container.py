import numpy as np
import pytest

from evstereo import EmptyWindowError, EventsError
from evstereo.events import Events


def make(**overrides):
    fields = dict(x=[0, 1, 2], y=[0, 1, 2], t=[0, 5, 9], p=[1, -1, 1], height=3, width=3)
    fields.update(overrides)
    return Events(**fields)


def test_dtypes_and_length():
    ev = make()
    assert len(ev) == 3
    assert (ev.x.dtype, ev.y.dtype, ev.t.dtype, ev.p.dtype) == (
        np.uint16,
        np.uint16,
        np.int64,
        np.int8,
    )
    assert ev.sensor_size == (3, 3)
    assert ev.duration_us == 9


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(t=[0, 9, 5]), "sorted"),
        (dict(x=[0, 1, 3]), r"events.x must lie in \[0, 3\)"),
        (dict(y=[-1, 1, 2]), "events.y must lie"),
        (dict(p=[1, 2, 1]), "polarity"),
        (dict(p=[1, -1]), "one length"),
        (dict(x=[0.5, 1, 2]), "non-integer"),
        (dict(height=0), "sensor size"),
    ],
)
def test_bad_inputs_raise(overrides, message):
    with pytest.raises(EventsError, match=message):
        make(**overrides)


def test_binary_polarity_is_mapped():
    ev = make(p=np.array([0, 1, 0], dtype=np.uint8))
    assert ev.p.tolist() == [-1, 1, -1]
    ev = make(p=np.array([True, False, True]))
    assert ev.p.tolist() == [1, -1, 1]


def test_window_is_a_view_found_by_binary_search():
    ev = make()
    w = ev.window(1, 9)
    assert w.t.tolist() == [5]
    assert np.shares_memory(w.t, ev.t)
    assert len(ev.window(10, 20)) == 0
    with pytest.raises(EmptyWindowError, match="no events"):
        ev.window(10, 20, allow_empty=False)
    with pytest.raises(EventsError, match="before its start"):
        ev.window(5, 1)


def test_structured_round_trip_and_concatenate():
    ev = make()
    for mode in ("signed", "binary"):
        back = Events.from_structured(ev.to_structured(mode), 3, 3)
        assert back.equals(ev)
    both = Events.concatenate([ev, ev.shifted(10)])
    assert len(both) == 6 and both.t.tolist() == [0, 5, 9, 10, 15, 19]
    with pytest.raises(EventsError, match="sorted"):
        Events.concatenate([ev.shifted(10), ev])
    with pytest.raises(EventsError, match="fields"):
        Events.from_structured(np.zeros(2, dtype=[("x", "u2")]), 3, 3)


def test_empty_stream():
    ev = Events.empty(4, 5)
    assert len(ev) == 0 and ev.duration_us == 0
    with pytest.raises(EmptyWindowError):
        _ = ev.t_start_us
