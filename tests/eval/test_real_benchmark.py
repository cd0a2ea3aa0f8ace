"""Tests of the real-image benchmark (tiny written scenes; one real case when shared data is
present)."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from evstereo.errors import ConfigError
from evstereo.eval.real_benchmark import (
    ROW_KEYS,
    BenchmarkGrid,
    case_metrics,
    evaluate_case,
    run_real_benchmark,
    summary,
)
from evstereo.eval.real_cases import build_case


def write_scene(folder: Path, height: int = 40, width: int = 64, disparity_px: int = 4) -> None:
    """A Middlebury-2003-layout scene: smooth texture, constant disparity, unknown top rows."""
    folder.mkdir(parents=True)
    rng = np.random.default_rng(0)
    texture = cv2.GaussianBlur(rng.random((height, width, 3)).astype(np.float32), (0, 0), 1.2)
    texture = (texture - texture.min()) / (texture.max() - texture.min())
    right = (texture * 200 + 30).astype(np.uint8)
    cv2.imwrite(str(folder / "im6.png"), right)
    cv2.imwrite(str(folder / "im2.png"), np.roll(right, disparity_px, axis=1))
    disparity = np.full((height, width), 4 * disparity_px, np.uint8)
    disparity[:2] = 0
    cv2.imwrite(str(folder / "disp2.png"), disparity)


def test_case_metrics_known_values() -> None:
    truth = np.array([[1.0, 2.0, np.nan], [4.0, 0.0, 2.0]])
    pred = np.array([[1.5, np.nan, 9.0], [4.0, 7.0, 6.0]])
    m = case_metrics(pred, truth)
    # valid: 1, 2, 4, 2 (4 pixels); covered: 1 -> 0.5, 4 -> 0, 2 -> 4
    assert m["coverage"] == pytest.approx(0.75)
    assert m["epe"] == pytest.approx(4.5 / 3)
    assert m["bad1"] == pytest.approx(1 / 3) and m["bad3"] == pytest.approx(1 / 3)
    empty = case_metrics(np.full((2, 2), np.nan), np.ones((2, 2)))
    assert empty["coverage"] == 0.0 and math.isnan(empty["epe"])


def test_benchmark_rows_on_a_written_scene(tmp_path: Path) -> None:
    write_scene(tmp_path / "middlebury2003-cones")
    grid = BenchmarkGrid(
        scales={"middlebury2003-cones": (1.0,)},
        motions=("pan", "jitter"),
        presets=("clean",),
    )
    sources = []

    class Constant:  # a matcher giving 2 px everywhere
        def disparity(self, left, events, **_):
            return np.full(left.shape[:2], 2.0, np.float32)

    def adapter(case):  # stands in for evstereo.train.adapt.case_adapter
        sources.append(case.motion)
        return Constant()

    models = ["edge-sgbm", "sgbm-voxel", "constant", "sgbm-intensity", "adapted"]
    result = run_real_benchmark(tmp_path, models=models, grid=grid, adapter=adapter)
    rows = result["rows"]
    assert sources == ["pan"]
    assert len(result["cases"]) == 2
    assert [r["model"] for r in rows] == [*models[:4], *models[:4], "adapted"]
    assert all(tuple(r) == ROW_KEYS for r in rows)
    adapted = [r for r in rows if r["model"] == "adapted"]
    assert adapted[0]["motion"] == "jitter" and adapted[0]["epe"] == pytest.approx(2.0)
    constant = [r for r in rows if r["model"] == "constant"]
    assert all(r["epe"] == pytest.approx(0.0) and r["coverage"] == 1.0 for r in constant)
    intensity = [r for r in rows if r["model"] == "sgbm-intensity"][0]
    assert intensity["epe"] < 0.5 and 0.5 < intensity["coverage"] <= 1.0
    assert rows[0]["case"] == "middlebury2003-cones/pan/clean/40x64"
    means = {r["model"]: r for r in summary(rows)}
    assert means["adapted"]["cases"] == 1 and means["edge-sgbm"]["cases"] == 2
    assert set(result["predict_seconds"]) == set(models)


def test_benchmark_without_scenes(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no Middlebury scene folder"):
        run_real_benchmark(tmp_path, models=["constant"])


def test_grid_sizes() -> None:
    full, quick = BenchmarkGrid.full(), BenchmarkGrid.quick()
    count = sum(len(v) for v in full.scales.values()) * len(full.motions) * len(full.presets)
    assert count == 48
    assert sum(len(v) for v in quick.scales.values()) * len(quick.motions) == 6


def test_edge_sgbm_beats_the_constant_on_real_cones(shared_data: Path) -> None:
    case = build_case(shared_data / "stereo" / "middlebury2003-cones", "pan", "clean", 160 / 450)
    rows = {r["model"]: r for r in evaluate_case(case, {}, ["constant", "sgbm-intensity"])}
    from evstereo.eval.edge_sgbm import EdgeSgbm

    edge = evaluate_case(case, {"edge-sgbm": EdgeSgbm()}, ["edge-sgbm"])[0]
    assert edge["epe"] < rows["constant"]["epe"]
    assert rows["sgbm-intensity"]["epe"] < edge["epe"]
    assert rows["constant"]["coverage"] == 1.0


def test_pretrain_gray_row_matches_the_real_intensity_pair(tmp_path: Path) -> None:
    """The intensity-intensity net sees the real right image, once per case; an event net in
    its place is refused."""
    from evstereo.testing import tiny_stereo_run

    write_scene(tmp_path / "middlebury2003-cones")
    grid = BenchmarkGrid(
        scales={"middlebury2003-cones": (1.0,)}, motions=("pan", "zoom"), presets=("clean",)
    )
    gray_run = tiny_stereo_run(tmp_path / "gray", right_input="gray")
    result = run_real_benchmark(
        tmp_path, models=["pretrain-gray", "constant"], grid=grid, pretrain_model=gray_run
    )
    rows = [r for r in result["rows"] if r["model"] == "pretrain-gray"]
    assert len(rows) == 2 and all(r["coverage"] == 1.0 for r in rows)
    assert rows[0]["epe"] == pytest.approx(rows[1]["epe"]), "no events: the motion cannot matter"
    assert 0 <= rows[0]["epe"] < 16
    voxel_run = tiny_stereo_run(tmp_path / "voxel")
    with pytest.raises(ConfigError, match="intensity-intensity"):
        run_real_benchmark(tmp_path, models=["pretrain-gray"], grid=grid, pretrain_model=voxel_run)
