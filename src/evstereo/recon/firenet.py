"""FireNet: a small, fast recurrent net from voxel grids to intensity images.

After Scheerlinck, Rebecq, Gehrig, Barnes, Mahony and Scaramuzza, "Fast Image Reconstruction
with an Event Camera" (WACV 2020), written here from the paper's description: a head 3x3
convolution, a ConvGRU, a residual block, a second ConvGRU, a second residual block and a 1x1
prediction, all at full resolution with ``base_channels`` (16) channels. About 38k parameters
with 5 bins. The paper's prediction layer is linear; here a sigmoid follows it, so that every
reconstructor returns images in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor

from evstereo.errors import ShapeError
from evstereo.recon.base import (
    ReconNet,
    ReconOutput,
    RecurrentState,
    check_odd_fields,
    check_positive_fields,
    check_voxel,
)
from evstereo.recon.layers import ConvGRUCell, ConvLayer, ResidualBlock


@dataclass(frozen=True)
class FireNetConfig:
    """The FireNet architecture.

    Attributes:
        arch: always ``"firenet"``.
        num_bins: voxel-grid time bins ``B`` (input channels).
        base_channels: channels of every layer.
        kernel_size: kernel of the head and residual convolutions.
        recurrent_kernel_size: kernel of the ConvGRU gate convolutions.
    """

    arch: Literal["firenet"] = "firenet"
    num_bins: int = 5
    base_channels: int = 16
    kernel_size: int = 3
    recurrent_kernel_size: int = 3

    def __post_init__(self) -> None:
        check_positive_fields(self, ("num_bins", "base_channels"))
        check_odd_fields(self, ("kernel_size", "recurrent_kernel_size"))


class FireNet(ReconNet):
    """The FireNet recurrent net (no down-sampling: any ``H, W``).

    Args:
        config: the architecture (keyword-only).

    Shapes: ``forward(voxel (N, B, H, W), state) -> ReconOutput(image (N, 1, H, W), state)``,
    the state a pair of ``(N, base_channels, H, W)`` ConvGRU hidden tensors.

    Examples:
        >>> net = FireNet()
        >>> image, state = net(torch.zeros(2, 5, 7, 9), None)
        >>> tuple(image.shape), net.num_parameters()
        ((2, 1, 7, 9), 37777)
    """

    def __init__(self, *, config: FireNetConfig | None = None) -> None:
        super().__init__()
        config = config or FireNetConfig()
        self.config = config
        self.num_bins = config.num_bins
        c, k, kr = config.base_channels, config.kernel_size, config.recurrent_kernel_size
        self.head = ConvLayer(config.num_bins, c, kernel_size=k, relu=True)
        self.gru1 = ConvGRUCell(c, c, kernel_size=kr)
        self.res1 = ResidualBlock(c, kernel_size=k)
        self.gru2 = ConvGRUCell(c, c, kernel_size=kr)
        self.res2 = ResidualBlock(c, kernel_size=k)
        self.predict = ConvLayer(c, 1, kernel_size=1, relu=False)

    def forward(self, voxel: Tensor, state: RecurrentState = None) -> ReconOutput:
        voxel = check_voxel(voxel, self.num_bins)
        state1, state2 = self._check_state(state, voxel)
        h1 = self.gru1(self.head(voxel), state1)
        h2 = self.gru2(self.res1(h1), state2)
        image = torch.sigmoid(self.predict(self.res2(h2)))
        return ReconOutput(image, (h1, h2))

    def _check_state(self, state: RecurrentState, voxel: Tensor) -> tuple[object, object]:
        if state is None:
            return None, None
        if not isinstance(state, tuple) or len(state) != 2:
            raise ShapeError(
                f"firenet state must be None or a pair of tensors, got {type(state).__name__}"
            )
        expected = (voxel.shape[0], self.config.base_channels, *voxel.shape[2:])
        for hidden in state:
            if tuple(hidden.shape) != expected:
                raise ShapeError(
                    f"firenet state has shape {tuple(hidden.shape)}, the voxel needs {expected}; "
                    "start a new stream (state=None) when the size changes"
                )
        return state
