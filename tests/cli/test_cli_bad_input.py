"""Bad input to every command: exit 2 with one ``error:`` line, and no output file left behind.

Each case found by fuzzing the CLI is a named test here.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from evstereo.cli import main
from evstereo.events import write
from evstereo.testing import random_events, tiny_stereo_run
from evstereo.viz import save_png

H, W = 24, 40


def one_error_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def files_in(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def events_file(tmp_path, rng):
    path = tmp_path / "events.npz"
    write(random_events(rng, 2000, H, W, span_us=60_000), path)
    return path


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("not a folder\n")
    return path


# --- info / convert ----------------------------------------------------------------------


def test_info_with_an_unknown_reader_option(events_file, capsys):
    assert main(["info", str(events_file), "-o", "bogus=1"]) == 2
    one_error_line(capsys, "the npz reader has no option 'bogus'")


def test_info_with_an_option_of_the_wrong_type(tmp_path, capsys):
    (tmp_path / "ev.txt").write_text("0.1 1 2 1\n")
    assert main(["info", str(tmp_path / "ev.txt"), "-o", "chunk_bytes=abc"]) == 2
    one_error_line(capsys, "chunk_bytes takes a whole number")


def test_info_of_an_empty_npy(tmp_path, capsys):
    (tmp_path / "empty.npy").write_bytes(b"")
    assert main(["info", str(tmp_path / "empty.npy")]) == 2
    one_error_line(capsys, "empty.npy is empty")


@pytest.mark.parametrize("time", ["nan", "inf", "1e300"])
def test_convert_refuses_a_text_time_that_is_not_a_time(tmp_path, capsys, time):
    source = tmp_path / "ev.txt"
    source.write_text(f"0.1 1 2 1\n{time} 1 2 1\n")
    assert main(["convert", str(source), str(tmp_path / "out.h5")]) == 2
    one_error_line(capsys, "ev.txt: time t[1]")
    assert not (tmp_path / "out.h5").exists()


def test_convert_to_a_folder(tmp_path, events_file, capsys):
    folder = tmp_path / "folder"
    folder.mkdir()
    assert main(["convert", str(events_file), str(folder)]) == 2
    one_error_line(capsys, f"cannot write {folder}: it is a folder")
    assert files_in(folder) == []


def test_convert_to_a_path_under_a_file(tmp_path, events_file, a_file, capsys):
    assert main(["convert", str(events_file), str(a_file / "out.h5")]) == 2
    one_error_line(capsys, f"{a_file} is a file, not a folder")
    assert a_file.read_text() == "not a folder\n"


def test_info_of_a_truncated_stream_warns_on_one_line(tmp_path, shared_data, capsys):
    pytest.importorskip("faery")
    raw = (shared_data / "real-events" / "evt2_sample.raw").read_bytes()
    path = tmp_path / "cut.raw"
    path.write_bytes(raw[: len(raw) // 2 + 2])
    assert main(["info", "--json", str(path)]) == 0
    captured = capsys.readouterr()
    warning = [line for line in captured.err.splitlines() if line.strip()]
    assert len(warning) == 1 and warning[0].startswith("warning: ")
    assert "byte(s) at its end left undecoded" in warning[0] and '"count"' in captured.out


# --- predict -------------------------------------------------------------------------------


@pytest.fixture
def model_run(tmp_path):
    """A run folder of a tiny untrained voxel model."""
    run = tiny_stereo_run(tmp_path / "run")
    return run


@pytest.fixture
def predict_args(tmp_path, rng, events_file, model_run):
    left = save_png(tmp_path / "left.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    return ["predict", "--left", str(left), "--events", str(events_file), "--model", str(model_run)]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA GPU")
def test_predict_on_cuda_without_a_gpu(tmp_path, predict_args, capsys):
    out = tmp_path / "out" / "d.npy"
    assert main([*predict_args, "--out", str(out), "--device", "cuda"]) == 2
    one_error_line(capsys, "device 'cuda' was asked for but torch sees no CUDA GPU")
    assert not out.parent.exists()


def test_predict_on_an_unknown_device(tmp_path, predict_args, capsys):
    assert main([*predict_args, "--out", str(tmp_path / "d.npy"), "--device", "gpu0"]) == 2
    one_error_line(capsys, "unknown device 'gpu0'")
    assert not (tmp_path / "d.npy").exists()


def test_predict_out_under_a_file(predict_args, a_file, capsys):
    assert main([*predict_args, "--out", str(a_file / "d.npy")]) == 2
    one_error_line(capsys, "is a file, not a folder")


def test_predict_preview_path_is_a_folder_nothing_written(tmp_path, predict_args, capsys):
    (tmp_path / "d_color.png").mkdir()
    assert main([*predict_args, "--out", str(tmp_path / "d.npy")]) == 2
    one_error_line(capsys, "d_color.png: it is a folder")
    assert not (tmp_path / "d.npy").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_predict_writes_both_files_or_neither(tmp_path, predict_args, monkeypatch):
    """A failure while writing the preview leaves no OUT behind (the two are staged together)."""
    import evstereo.viz

    def broken_png(path, image):
        raise OSError("disk full")

    monkeypatch.setattr(evstereo.viz, "save_png", broken_png)
    assert main([*predict_args, "--out", str(tmp_path / "d.npy")]) == 2
    assert not (tmp_path / "d.npy").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]
    monkeypatch.undo()
    assert main([*predict_args, "--out", str(tmp_path / "d.npy")]) == 0
    assert (tmp_path / "d.npy").is_file() and (tmp_path / "d_color.png").is_file()


# --- commands writing folders or several files ---------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["rectify", "--calib", "c.yaml", "--left", "l.png", "--events", "e.h5", "--out", "{f}"],
        [
            "deblur",
            "--image",
            "i.png",
            "--events",
            "e.h5",
            "--t-start-us",
            "0",
            "--t-end-us",
            "1",
            "--out",
            "{f}",
        ],
        ["simulate", "--config", "c.yaml", "--out", "{f}"],
        ["simulate-video", "frames", "--out", "{f}/x.h5"],
        ["convert-stereoblur", "src", "--out", "{f}"],
        ["demo", "--out", "{f}"],
        ["train", "--config", "c.yaml", "--out", "{f}"],
        ["reconstruct", "e.h5", "--out", "{f}"],
        [
            "align",
            "--left",
            "l.png",
            "--events",
            "e.h5",
            "--disparity",
            "d.npy",
            "--out",
            "{f}/x.h5",
        ],
        ["eval", "stereo", "--model", "m", "--data", "d", "--json", "{f}/x.json"],
    ],
    ids=lambda argv: argv[0] if argv[0] != "eval" else "eval-stereo",
)
def test_an_output_under_a_file_stops_the_command_first(a_file, capsys, argv):
    assert main([arg.replace("{f}", str(a_file)) for arg in argv]) == 2
    one_error_line(capsys, str(a_file), "is a file")
    assert a_file.read_text() == "not a folder\n"


def test_align_output_twice_named(tmp_path, capsys):
    out = tmp_path / "aligned_after.png"
    argv = ["align", "--left", "l.png", "--events", "e.h5", "--disparity", "d.npy"]
    assert main([*argv, "--out", str(out)]) == 2
    one_error_line(capsys, "is named twice")


def test_an_unreadable_input_is_one_line(tmp_path, capsys):
    (tmp_path / "dir.txt").mkdir()
    assert main(["info", "--format", "text", str(tmp_path / "dir.txt")]) == 2
    one_error_line(capsys, "dir.txt")


@pytest.mark.parametrize(
    ("error", "needle"),
    [
        (EOFError("No data left in file"), "error: a file ended early: No data left in file"),
        (PermissionError(13, "Permission denied", "ev.h5"), "Permission denied"),
    ],
)
def test_an_eof_or_os_error_deep_inside_is_one_line_and_exit_2(
    monkeypatch, events_file, capsys, error, needle
):
    """click turns an EOFError into 'aborted' (exit 1); an OSError would be a traceback."""
    import evstereo.events.io as io

    def failing(*args, **kwargs):
        raise error

    monkeypatch.setattr(io, "read", failing)
    assert main(["info", str(events_file)]) == 2
    one_error_line(capsys, needle)
