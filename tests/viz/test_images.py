"""PNG files (8-bit, 16-bit disparity) and contact sheets."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from evstereo.errors import FormatError, ShapeError
from evstereo.viz import (
    contact_sheet,
    read_disparity_png,
    read_png,
    save_png,
    to_uint8,
    write_disparity_png,
)


def test_save_png_uint8_rgb_and_gray_round_trip(tmp_path, rng):
    rgb = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    gray = rng.integers(0, 256, (5, 7), dtype=np.uint8)
    np.testing.assert_array_equal(read_png(save_png(tmp_path / "rgb.png", rgb)), rgb)
    np.testing.assert_array_equal(read_png(save_png(tmp_path / "gray.png", gray)), gray)


def test_save_png_float_is_scaled_and_clipped(tmp_path):
    image = np.array([[0.0, 0.5, 1.0, 1.2, -0.1]], dtype=np.float32)
    back = read_png(save_png(tmp_path / "f.png", image))
    assert back.dtype == np.uint8 and back.tolist() == [[0, 128, 255, 255, 0]]


def test_save_png_rejects_bad_input(tmp_path):
    target = tmp_path / "x.png"
    with pytest.raises(ShapeError, match="NaN"):
        save_png(target, np.full((2, 2), np.nan))
    with pytest.raises(ShapeError, match=r"\(H, W\) or \(H, W, 3\)"):
        save_png(target, np.zeros((2, 2, 4), np.uint8))
    with pytest.raises(ShapeError, match="dtype int64"):
        save_png(target, np.zeros((2, 2), np.int64))
    assert not target.exists()


def test_png_writes_are_atomic(tmp_path, monkeypatch):
    target = tmp_path / "sub" / "x.png"
    first = np.full((3, 3), 7, np.uint8)
    save_png(target, first)
    assert [p.name for p in target.parent.iterdir()] == ["x.png"]

    def crash(self, data):
        self.open("wb").write(data[:10])  # half a file, then the crash
        raise OSError("disk full")

    monkeypatch.setattr(type(target), "write_bytes", crash)
    with pytest.raises(OSError, match="disk full"):
        save_png(target, np.zeros((3, 3), np.uint8))
    with pytest.raises(OSError, match="disk full"):
        write_disparity_png(target.with_name("d.png"), np.ones((2, 2)))
    monkeypatch.undo()
    np.testing.assert_array_equal(read_png(target), first)  # the old file is intact
    assert [p.name for p in target.parent.iterdir()] == ["x.png"]  # no temporary left


def test_read_png_errors(tmp_path):
    with pytest.raises(FormatError, match="no image file"):
        read_png(tmp_path / "missing.png")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(FormatError, match="cannot|can decode"):
        read_png(bad)


def test_disparity_png_exact_round_trip(tmp_path):
    d = np.array([[0.0, 1 / 256, 12.5, np.nan], [255.99609375, 3.0, np.inf, 0.001]])
    path = write_disparity_png(tmp_path / "d.png", d)
    raw = read_png(path)
    assert raw.dtype == np.uint16
    assert raw.tolist() == [[1, 1, 3200, 0], [65535, 768, 0, 1]]  # tiny valid values -> 1
    back = read_disparity_png(path)
    assert back.dtype == np.float32 and back.shape == (2, 4)
    assert np.isnan(back[0, 3]) and np.isnan(back[1, 2])
    assert back[0, 2] == 12.5 and back[1, 0] == 255.99609375 and back[1, 1] == 3.0


def test_disparity_png_errors(tmp_path):
    with pytest.raises(ShapeError, match=r"in \[0, 255.996\]"):
        write_disparity_png(tmp_path / "d.png", np.array([[300.0]]))
    with pytest.raises(ShapeError, match=r"in \[0, 255.996\]"):
        write_disparity_png(tmp_path / "d.png", np.array([[-1.0]]))
    with pytest.raises(ShapeError, match=r"real \(H, W\)"):
        write_disparity_png(tmp_path / "d.png", np.zeros((2, 2, 1)))
    save_png(tmp_path / "rgb.png", np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(FormatError, match="single-channel 16-bit"):
        read_disparity_png(tmp_path / "rgb.png")


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    codes=hnp.arrays(
        np.uint16,
        hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=9),
        elements=st.integers(0, 65535),
    )
)
def test_property_disparity_png_round_trip(tmp_path, codes):
    """Every multiple of 1/256 in [1/256, 255.996] survives exactly; 0 codes are invalid."""
    d = np.where(codes == 0, np.nan, codes / 256.0)
    path = write_disparity_png(tmp_path / "p.png", d)
    back = read_disparity_png(path)
    np.testing.assert_array_equal(np.isnan(back), codes == 0)
    np.testing.assert_array_equal(back[codes > 0], (codes[codes > 0] / 256.0).astype(np.float32))
    np.testing.assert_array_equal(read_png(path), codes)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    d=hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=6),
        elements=st.one_of(st.floats(0, 255.99), st.just(np.nan)),
    )
)
def test_property_disparity_png_error_bound(tmp_path, d):
    back = read_disparity_png(write_disparity_png(tmp_path / "q.png", d))
    valid = ~np.isnan(d)
    np.testing.assert_array_equal(np.isnan(back), ~valid)
    # Half a code at most; valid values under 1/512 px are kept valid as 1/256 px.
    bound = np.where(d[valid] < 1 / 512, 1 / 256, 1 / 512) + 1e-9
    assert np.all(np.abs(back[valid] - d[valid]) <= bound)


def test_to_uint8():
    assert to_uint8(np.array([[True, False]])).tolist() == [[255, 0]]
    image = np.zeros((2, 2), np.uint8)
    assert to_uint8(image) is image


def test_contact_sheet_layout():
    a = np.zeros((2, 3), np.uint8)
    b = np.full((4, 1, 3), 0.5)
    c = np.ones((1, 1))
    sheet = contact_sheet([a, b, c], columns=2, pad_px=1)
    assert sheet.dtype == np.uint8 and sheet.shape == (2 * 5 + 1, 2 * 4 + 1, 3)
    assert np.all(sheet[1:3, 1:4] == 0)  # a, top-left cell
    assert np.all(sheet[1:5, 5:6] == 128)  # b, top-right cell
    assert np.all(sheet[6:7, 1:2] == 255) and np.all(sheet[0] == 255)
    assert contact_sheet([a], columns=4, pad_px=0).shape == (2, 3, 3)


def test_contact_sheet_errors():
    with pytest.raises(ShapeError, match="at least one image"):
        contact_sheet([], columns=2)
    with pytest.raises(ValueError, match="columns must be >= 1"):
        contact_sheet([np.zeros((2, 2))], columns=0)
