"""`evstereo info` and `evstereo convert` through evstereo.cli.main."""

from __future__ import annotations

import json

import pytest

import evstereo.cli.convert  # noqa: F401  (registers the command if cli/__init__ does not yet)
import evstereo.cli.info  # noqa: F401
from evstereo.cli import main
from evstereo.events import Events
from evstereo.events.io import detect_format, read, write


@pytest.fixture
def small_file(tmp_path):
    ev = Events(
        x=[0, 1, 2, 3],
        y=[0, 1, 0, 1],
        t=[1_000, 2_000, 3_000, 501_000],
        p=[1, -1, 1, 1],
        height=2,
        width=4,
    )
    path = tmp_path / "ev.npz"
    write(ev, path)
    return ev, path


def test_info_table(small_file, capsys):
    _, path = small_file
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "npz" in out and "2 x 4" in out
    assert "0.500000 s" in out and "0.0000 Mev/s" not in out
    assert "0.7500" in out  # ON fraction


def test_info_json(small_file, capsys):
    _, path = small_file
    assert main(["info", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["format"] == "npz" and data["count"] == 4
    assert (data["height"], data["width"]) == (2, 4)
    assert data["duration_s"] == 0.5 and data["rate_ev_per_s"] == 8.0
    assert data["on_fraction"] == 0.75 and data["t_start_us"] == 1000


def test_info_real_aedat4(shared_data, capsys):
    assert main(["info", str(shared_data / "real-events" / "sample.aedat4"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["format"] == "aedat4" and data["count"] == 111_954
    assert (data["height"], data["width"]) == (240, 320)


def test_info_unknown_format_exits_2(tmp_path, capsys):
    path = tmp_path / "x.bin"
    path.write_bytes(b"nothing")
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "known formats" in err and "Traceback" not in err


def test_info_bad_option_exits_2(small_file, capsys):
    _, path = small_file
    assert main(["info", str(path), "--option", "novalue"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_convert_default_is_dsec(small_file, tmp_path, capsys):
    ev, path = small_file
    out = tmp_path / "out.events"
    assert main(["convert", str(path), str(out)]) == 0
    assert "wrote 4 events (2x4) as dsec" in capsys.readouterr().out
    assert detect_format(out) == "dsec" and read(out, format="dsec").equals(ev)


@pytest.mark.parametrize("fmt", ["dsec", "event_utils", "text", "npz"])
def test_convert_formats_with_window(small_file, tmp_path, fmt, capsys):
    ev, path = small_file
    out = tmp_path / f"out.{fmt}"
    code = main(
        [
            "convert",
            str(path),
            str(out),
            "--format",
            fmt,
            "--t-start-us",
            "2000",
            "--t-end-us",
            "4000",
        ]
    )
    assert code == 0
    assert f"wrote 2 events (2x4) as {fmt}" in capsys.readouterr().out
    back = read(out, format=fmt)
    assert back.equals(ev.window(2000, 4000))
    assert not list(tmp_path.glob("*.part"))  # written atomically, nothing left over


def test_convert_real_evt3_to_dsec_window(shared_data, tmp_path, capsys):
    src = shared_data / "real-events" / "evt3_sample.raw"
    out = tmp_path / "evt3.h5"
    whole = read(src)
    t0 = whole.t_start_us
    assert main(["convert", str(src), str(out), "--t-end-us", str(t0 + 2000)]) == 0
    back = read(out)
    assert back.sensor_size == (720, 1280) and back.equals(whole.window(t0, t0 + 2000))


def test_convert_missing_input_exits_2(tmp_path, capsys):
    assert main(["convert", str(tmp_path / "none.h5"), str(tmp_path / "o.h5")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "o.h5").exists()
