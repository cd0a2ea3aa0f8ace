"""predict_recording: both layouts, one file per frame equal to single-pair predict, previews,
errors, and no half-written output folder."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from evstereo.errors import ConfigError, FormatError, ShapeError
from evstereo.events import Events, read, write
from evstereo.pipeline import StereoPipeline
from evstereo.recording import DsecRecording, FolderRecording, predict_recording
from evstereo.testing import tiny_stereo_run
from evstereo.viz import read_disparity_png, read_png, save_png

H, W = 24, 40
FRAME_T = [30_000, 50_000, 70_000, 90_000]

pytestmark = pytest.mark.usefixtures("one_thread")


def tiny_run(folder, bins: int = 3, window_ms: float = 20) -> None:
    tiny_stereo_run(folder, num_bins=bins, window_ms=window_ms)


@pytest.fixture(scope="module")
def pipe(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    tiny_run(run)
    return StereoPipeline.load(run)


def write_recording(root, rng, *, events_name="events.h5", t0_us=0, frames=FRAME_T):
    """``root/left/*.png`` (RGB uint8), ``root/left/timestamps.txt``, ``root/<events_name>``."""
    left = root / "left"
    for i in range(len(frames)):
        save_png(left / f"{i:06d}.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    (left / "timestamps.txt").write_text("".join(f"{t}\n" for t in frames))
    n = 6000
    events = Events(
        x=rng.integers(0, W, n),
        y=rng.integers(0, H, n),
        t=np.sort(rng.integers(t0_us, 100_000, n)),
        p=rng.choice(np.array([-1, 1], np.int8), n),
        height=H,
        width=W,
    )
    write(events, root / events_name)
    return left, root / events_name


@pytest.mark.parametrize("events_name", ["events.h5", "events.npz"])
@pytest.mark.parametrize("disparity_format", ["png", "npy"])
def test_folder_recording_equals_single_pair_predict(
    pipe, tmp_path, rng, events_name, disparity_format
):
    left, events = write_recording(tmp_path, rng, events_name=events_name)
    recording = FolderRecording(left, None, events)
    assert len(recording) == 4 and (recording.height, recording.width) == (H, W)
    out = tmp_path / "out"
    result = predict_recording(
        pipe, recording, out, disparity_format=disparity_format, preview="strip"
    )
    names = [f"{i:06d}.{disparity_format}" for i in range(4)]
    assert [p.name for p in result.files] == names
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*names, "preview.png", "timestamps.txt"]
    )
    assert (out / "timestamps.txt").read_text().split() == [str(t) for t in FRAME_T]
    assert result.empty == [] and len(result.seconds) == 4 and result.frames_per_s > 0
    stream = read(events)
    for i, t in enumerate(FRAME_T):
        expected, _ = pipe.predict(read_png(left / f"{i:06d}.png"), stream, t_end_us=t)
        one_pass = pipe.disparity(read_png(left / f"{i:06d}.png"), stream, t_end_us=t)
        np.testing.assert_array_equal(one_pass, expected)
        if disparity_format == "png":
            got = read_disparity_png(out / names[i])
            stored = np.maximum(np.round(expected * 256), 1) / 256  # a valid 0 is stored as 1
            np.testing.assert_allclose(got, stored, atol=1e-6)
        else:
            got = np.load(out / names[i])
            assert got.dtype == np.float32 and got.shape == (H, W)
            np.testing.assert_array_equal(got, expected)
    strip = read_png(result.preview)
    assert strip.ndim == 3 and strip.shape[0] > H and strip.shape[1] > 4 * W
    assert not list(tmp_path.glob(".out.*"))  # the staging folder was renamed


def test_a_frame_without_events_gets_an_invalid_map(pipe, tmp_path, rng):
    left, events = write_recording(tmp_path, rng, t0_us=35_000, frames=[10_000, 60_000])
    result = predict_recording(
        pipe, FolderRecording(left, None, events), tmp_path / "out", disparity_format="npy"
    )
    assert result.empty == ["000000"]
    assert np.isnan(np.load(result.files[0])).all()
    assert np.isfinite(np.load(result.files[1])).all()


def test_video_preview_or_strip_fallback(pipe, tmp_path, rng):
    left, events = write_recording(tmp_path, rng)
    result = predict_recording(pipe, FolderRecording(left, None, events), tmp_path / "out")
    assert result.preview is not None and result.preview.is_file()
    assert result.preview.name in ("preview.mp4", "preview.png")
    if result.preview.suffix == ".mp4":
        import cv2

        video = cv2.VideoCapture(str(result.preview))
        count = int(video.get(cv2.CAP_PROP_FRAME_COUNT))
        video.release()
        assert count == 4


def test_dsec_sequence_equals_the_loader_samples(pipe, tmp_path):
    from evstereo.data.dsec import DSEC
    from evstereo.data.layouts import write_dsec_sequence

    write_dsec_sequence(tmp_path, "zurich_city_00_a", images=3, seed=2)
    recording = DsecRecording(tmp_path / "zurich_city_00_a")
    out = tmp_path / "out"
    result = predict_recording(pipe, recording, out, disparity_format="npy", preview="none")
    reference = DSEC(tmp_path, ["zurich_city_00_a"], with_ground_truth=False, window_ms=20)
    assert len(result.files) == len(reference) == 3
    files = reference.sequences[0].image_files
    for path, sample in zip(result.files, reference, strict=True):
        assert path.stem == files[sample["frame_index"]].stem
        left = sample["left"].permute(1, 2, 0).numpy()
        expected, _ = pipe.predict(left, sample["right_events"], t_end_us=sample["t_us"])
        np.testing.assert_array_equal(np.load(path), expected)
    stamps = [int(v) for v in (out / "timestamps.txt").read_text().split()]
    assert stamps == [int(s["t_us"]) for s in reference]


def test_bad_inputs_raise_project_errors(pipe, tmp_path, rng):
    left, events = write_recording(tmp_path, rng)
    stamps = left / "timestamps.txt"
    with pytest.raises(FormatError, match="holds 3 timestamps for 4 left frames"):
        stamps.write_text("30000\n50000\n70000\n")
        FolderRecording(left, None, events)
    with pytest.raises(FormatError, match=r"must increase .* line 3 \(50000 us\)"):
        stamps.write_text("30000\n70000\n50000\n90000\n")
        FolderRecording(left, None, events)
    stamps.unlink()
    with pytest.raises(FormatError, match="no timestamps.txt in"):
        FolderRecording(left, None, events)
    with pytest.raises(FormatError, match="timestamp file .* does not exist"):
        FolderRecording(left, tmp_path / "missing.txt", events)
    stamps.write_text("".join(f"{t}\n" for t in FRAME_T))
    with pytest.raises(FormatError, match="no events file"):
        FolderRecording(left, None, tmp_path / "missing.h5")
    with pytest.raises(FormatError, match="no folder of left frames"):
        FolderRecording(tmp_path / "nope", stamps, events)
    wide = Events(x=[0, 50], y=[0, 1], t=[1, 2], p=[1, -1], height=H, width=60)
    write(wide, tmp_path / "wide.h5")
    with pytest.raises(ShapeError, match="rectify the events to the frames' grid"):
        predict_recording(pipe, FolderRecording(left, None, tmp_path / "wide.h5"), tmp_path / "o")
    recording = FolderRecording(left, None, events)
    with pytest.raises(ConfigError, match="disparity_format"):
        predict_recording(pipe, recording, tmp_path / "o", disparity_format="tif")  # type: ignore[arg-type]
    (tmp_path / "taken").mkdir()
    with pytest.raises(ConfigError, match="exists: pass overwrite"):
        predict_recording(pipe, recording, tmp_path / "taken")
    with pytest.raises(FormatError, match="not a DSEC sequence folder"):
        DsecRecording(tmp_path)
    assert not (tmp_path / "o").exists() and not list(tmp_path.glob(".o.*"))


def test_a_crash_leaves_no_output_folder(pipe, tmp_path, rng):
    left, events = write_recording(tmp_path, rng)
    calls = []

    class Failing:
        inputs, max_disp_px = pipe.inputs, pipe.max_disp_px

        def disparity(self, *args, **kwargs):
            calls.append(1)
            if len(calls) == 3:
                raise RuntimeError("boom")
            return pipe.disparity(*args, **kwargs)

    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="boom"):
        predict_recording(Failing(), FolderRecording(left, None, events), out)  # type: ignore[arg-type]
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


def test_overwrite_replaces_the_folder(pipe, tmp_path, rng):
    left, events = write_recording(tmp_path, rng)
    out = tmp_path / "out"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    recording = FolderRecording(left, None, events)
    result = predict_recording(pipe, recording, out, overwrite=True, preview="none")
    assert len(result.files) == 4 and not (out / "stale.txt").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]


def test_history_model_reads_the_longer_span(tmp_path, rng):
    """A model that reconstructs after K earlier windows gets K + 1 windows of events."""
    pipe_inputs = dataclasses.replace
    run = tmp_path / "run"
    tiny_run(run)
    pipe = StereoPipeline.load(run)
    left, events = write_recording(tmp_path, rng)
    spans = []
    recording = FolderRecording(left, None, events)
    original = recording.samples

    def spy(span_us):
        spans.append(span_us)
        return original(span_us)

    recording.samples = spy  # type: ignore[method-assign]
    pipe.inputs = pipe_inputs(pipe.inputs, recon_history=2)
    pipe.disparity = lambda left, events, **kw: np.zeros(left.shape[:2], np.float32)  # type: ignore[method-assign]
    predict_recording(pipe, recording, tmp_path / "out", preview="none")
    assert spans == [3 * 20_000]
