"""The real benchmark's per-case figure."""

from __future__ import annotations

import pytest

from evstereo.errors import ConfigError
from evstereo.eval.real_plots import plot_cases
from evstereo.viz import read_png


def rows() -> list[dict]:
    cases = ["cones/pan/clean/133x160", "cones/zoom/noisy/133x160", "tsukuba/pan/clean/144x192"]
    return [
        {"model": model, "case": case, "epe": 1.0 + i + j}
        for i, model in enumerate(("default", "constant", "unknown-row"))
        for j, case in enumerate(cases)
    ]


def test_the_figure_has_one_panel_per_scene_and_size(tmp_path) -> None:
    path = plot_cases(rows(), tmp_path / "sub" / "epe.png", models=("default", "constant", "x"))
    image = read_png(path)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    two_panels = image.shape[0]
    one = plot_cases(rows()[:2] + rows()[3:5], tmp_path / "one.png", models=("default",))
    assert read_png(one).shape[0] < two_panels  # one scene: a shorter figure
    assert not list(tmp_path.glob("**/*.tmp*"))


def test_no_known_row_is_an_error(tmp_path) -> None:
    with pytest.raises(ConfigError, match="none of the rows"):
        plot_cases(rows(), tmp_path / "x.png", models=("sgbm-voxel",))
    assert not (tmp_path / "x.png").exists()
