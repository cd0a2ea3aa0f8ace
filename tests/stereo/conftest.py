"""Tiny stereo configs shared by the stereo tests (the ``tiny`` fixture)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import pytest
import torch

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
def one_thread_per_test():
    """Run each stereo test on one intra-op thread, restoring the count afterwards.

    The tiny nets gain nothing from threads, and on the shared 2-core machine two spinning
    threads per process made these tests 10-20x slower.
    """
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
