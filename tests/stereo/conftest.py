"""Tiny stereo configs shared by the stereo tests (the ``tiny`` fixture)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import pytest

from evstereo.stereo import AANetOptions, DeepPrunerOptions, Modality, StereoConfig


def tiny_config(name: str, **changes: object) -> StereoConfig:
    """A net of a few thousand parameters: max_disp 16, widths 8, image / recon(1 ch)."""
    config = StereoConfig(
        name=name,
        max_disp_px=16,
        feature_sharing="modality_specific",
        left_modality=Modality("image", 1),
        right_modality=Modality("recon", 1),
        scales=(4, 8, 16),
        stem_width=8,
        widths=(8, 8, 8),
        feature_width=8,
        res_blocks=1,
        refinement_scales=(2, 1),
        refinement_width=8,
        aanet=AANetOptions(num_fusions=2, num_deformable=1),
        deeppruner=DeepPrunerOptions(
            patchmatch_samples=4,
            patchmatch_iterations=1,
            pruned_samples=3,
            range_width=8,
            aggregation_width=8,
        ),
    )
    return dataclasses.replace(config, **changes)


@pytest.fixture
def tiny() -> Callable[..., StereoConfig]:
    """``tiny(name, **changes)`` -> a tiny :class:`StereoConfig`."""
    return tiny_config


@pytest.fixture(autouse=True)
def one_thread_per_test(one_thread):
    """Every stereo test on one torch thread (the shared ``one_thread`` fixture)."""
    yield
