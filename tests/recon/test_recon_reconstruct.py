"""Tests of Reconstructor.reconstruct over event streams, synthetic and real."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evstereo.errors import EventsError, ShapeError
from evstereo.events import Events
from evstereo.recon import build
from evstereo.testing import random_events


def _aedat_events(path: Path, max_events: int = 60_000) -> Events:
    """The first events of an AEDAT4 file, decoded with aedat directly."""
    aedat = pytest.importorskip("aedat", reason="aedat (the 'formats' extra) is not installed")
    decoder = aedat.Decoder(str(path))
    stream = next(i for i, s in decoder.id_to_stream().items() if s["type"] == "events")
    size = decoder.id_to_stream()[stream]
    parts = []
    total = 0
    for packet in decoder:
        if packet["stream_id"] == stream and "events" in packet:
            parts.append(packet["events"])
            total += len(packet["events"])
            if total >= max_events:
                break
    raw = np.concatenate(parts)[:max_events]
    t = raw["t"].astype(np.int64)
    return Events(
        x=raw["x"],
        y=raw["y"],
        t=t - t[0],
        p=raw["on"],
        height=size["height"],
        width=size["width"],
    )


@pytest.fixture
def real_events(shared_data: Path) -> Events:
    return _aedat_events(shared_data / "real-events" / "sample.aedat4")


def test_filter_on_real_events(real_events: Events) -> None:
    times = np.linspace(real_events.t[-1] // 4, real_events.t[-1], 4).astype(np.int64)
    images = build("filter").reconstruct(real_events, times)
    assert images.shape == (4, 240, 320) and images.dtype == np.float32
    assert np.isfinite(images).all()
    assert images.min() >= 0 and images.max() <= 1
    for image in images:
        assert image.std() > 0.01  # not constant
    # pixels that saw more ON than OFF events end up brighter than mid gray, on average
    last = real_events.window(0, int(times[-1]))
    net = np.zeros((240, 320))
    np.add.at(net, (last.y, last.x), last.p)  # test-side check only
    assert images[-1][net >= 3].mean() > 0.5 > images[-1][net <= -3].mean()


def test_firenet_on_real_events(real_events: Events) -> None:
    rec = build("firenet", pretrained=False, base_channels=2)
    times = np.array([20_000, 40_000, 60_000])
    images = rec.reconstruct(real_events, times, num_bins=5)
    assert images.shape == (3, 240, 320)
    assert np.isfinite(images).all() and images.min() >= 0 and images.max() <= 1
    assert images[0].std() > 0


def test_reconstruct_recurrent_and_repeatable(rng) -> None:
    events = random_events(rng, 2_000, height=9, width=13, span_us=40_000)
    rec = build("e2vid", pretrained=False, base_channels=2, num_encoders=2)
    times = [10_000, 20_000, 30_000, 40_000]
    first = rec.reconstruct(events, times)
    again = rec.reconstruct(events, times)  # starts from reset: same output
    np.testing.assert_array_equal(first, again)
    assert first.shape == (4, 9, 13)
    fixed = rec.reconstruct(events, times, window_us=5_000)
    assert not np.allclose(first, fixed)


def test_reconstruct_empty_windows_and_errors(rng) -> None:
    events = random_events(rng, 100, height=4, width=5, span_us=1_000)
    rec = build("firenet", pretrained=False, base_channels=2)
    images = rec.reconstruct(events, [500, 5_000, 9_000])  # the last window is empty
    assert np.isfinite(images).all()
    assert not np.allclose(images[1], images[2])  # the state still advances
    with pytest.raises(EventsError, match="non-decreasing"):
        rec.reconstruct(events, [5, 1])
    with pytest.raises(EventsError, match="non-empty 1-D"):
        rec.reconstruct(events, [])
    with pytest.raises(EventsError, match="window_us must be positive"):
        rec.reconstruct(events, [5], window_us=0)
    with pytest.raises(ShapeError, match="num_bins=3"):
        rec.reconstruct(events, [5], num_bins=3)
    empty = build("filter").reconstruct(Events.empty(4, 5), [0, 100])
    np.testing.assert_allclose(empty, 0.5)
