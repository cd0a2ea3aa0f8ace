"""E2VID: a recurrent UNet from voxel grids to intensity images.

After Rebecq, Ranftl, Koltun and Scaramuzza, "High Speed and High Dynamic Range Video with an
Event Camera" (TPAMI 2019), written here from the paper's description:

- a head convolution (5x5, ``base_channels``) at full resolution;
- ``num_encoders`` recurrent encoders, each a stride-2 5x5 convolution (channels multiplied by
  2) followed by a ConvLSTM (or ConvGRU) cell with 3x3 gates;
- ``num_residual_blocks`` residual blocks at the coarsest scale;
- as many decoders, each a x2 bilinear up-sampling and a 5x5 convolution that halves the
  channels, fed the sum of the previous output and the matching encoder's output (sum skip
  connections);
- a 1x1 prediction from the sum of the last decoder's output and the head's output, and a
  sigmoid.

With the defaults (base 32, 3 encoders: four scales, full to 1/8) this is about 10.7M
parameters, in line with the paper's "about 10M". Inputs of any size are zero-padded
(no events) to a multiple of ``2 ** num_encoders`` and the output cropped back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from evstereo.errors import ConfigError, ShapeError
from evstereo.recon.base import (
    ReconNet,
    ReconOutput,
    RecurrentState,
    check_odd_fields,
    check_positive_fields,
    check_voxel,
)
from evstereo.recon.layers import ConvLayer, ResidualBlock, recurrent_cell


@dataclass(frozen=True)
class E2VIDConfig:
    """The E2VID architecture.

    Attributes:
        arch: always ``"e2vid"`` (names the architecture in YAML files and model cards).
        num_bins: voxel-grid time bins ``B`` (input channels).
        base_channels: channels of the head (doubled at each encoder).
        num_encoders: recurrent encoders, each halving the size (3 gives four scales).
        num_residual_blocks: residual blocks at the coarsest scale.
        kernel_size: kernel of the head, encoder and decoder convolutions.
        recurrent: ``"convlstm"`` (the paper's) or ``"convgru"``.
        recurrent_kernel_size: kernel of the recurrent cells' gate convolutions.
    """

    arch: Literal["e2vid"] = "e2vid"
    num_bins: int = 5
    base_channels: int = 32
    num_encoders: int = 3
    num_residual_blocks: int = 2
    kernel_size: int = 5
    recurrent: Literal["convlstm", "convgru"] = "convlstm"
    recurrent_kernel_size: int = 3

    def __post_init__(self) -> None:
        check_positive_fields(self, ("num_bins", "base_channels", "num_encoders"))
        if self.num_residual_blocks < 0:
            raise ConfigError(
                f"e2vid.num_residual_blocks must be >= 0, got {self.num_residual_blocks}"
            )
        check_odd_fields(self, ("kernel_size", "recurrent_kernel_size"))
        if self.recurrent not in ("convlstm", "convgru"):
            raise ConfigError(
                f"e2vid.recurrent must be 'convlstm' or 'convgru', got {self.recurrent!r}"
            )

    @property
    def pad_multiple(self) -> int:
        """Inputs are padded to a multiple of this (``2 ** num_encoders``)."""
        return 2**self.num_encoders


class _RecurrentEncoder(nn.Module):
    """Stride-2 convolution, then a recurrent cell; ``(x, state) -> (output, new_state)``."""

    def __init__(self, in_channels: int, out_channels: int, config: E2VIDConfig) -> None:
        super().__init__()
        self.down = ConvLayer(
            in_channels, out_channels, kernel_size=config.kernel_size, stride=2, relu=True
        )
        self.cell = recurrent_cell(
            config.recurrent,
            out_channels,
            out_channels,
            kernel_size=config.recurrent_kernel_size,
        )

    def forward(self, x: Tensor, state: object) -> tuple[Tensor, object]:
        new_state = self.cell(self.down(x), state)
        output = new_state[0] if isinstance(new_state, tuple) else new_state
        return output, new_state


class _UpsampleConv(nn.Module):
    """x2 bilinear up-sampling, then a convolution with a ReLU."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int) -> None:
        super().__init__()
        self.conv = ConvLayer(in_channels, out_channels, kernel_size=kernel_size, relu=True)

    def forward(self, x: Tensor) -> Tensor:
        x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
        return self.conv(x)


class E2VID(ReconNet):
    """The E2VID recurrent UNet.

    Args:
        config: the architecture (keyword-only).

    Shapes: ``forward(voxel (N, B, H, W), state) -> ReconOutput(image (N, 1, H, W), state)``;
    any ``H, W`` (padded inside to a multiple of ``2 ** num_encoders``).

    Examples:
        >>> net = E2VID(config=E2VIDConfig(base_channels=4, num_encoders=2))
        >>> image, state = net(torch.zeros(1, 5, 13, 21), None)
        >>> tuple(image.shape), len(state)
        ((1, 1, 13, 21), 2)
    """

    def __init__(self, *, config: E2VIDConfig | None = None) -> None:
        super().__init__()
        config = config or E2VIDConfig()
        self.config = config
        self.num_bins = config.num_bins
        base, k = config.base_channels, config.kernel_size
        channels = [base * 2**i for i in range(config.num_encoders + 1)]
        self.head = ConvLayer(config.num_bins, base, kernel_size=k, relu=True)
        self.encoders = nn.ModuleList(
            _RecurrentEncoder(channels[i], channels[i + 1], config)
            for i in range(config.num_encoders)
        )
        self.residual = nn.Sequential(
            *(ResidualBlock(channels[-1]) for _ in range(config.num_residual_blocks))
        )
        self.decoders = nn.ModuleList(
            _UpsampleConv(channels[i + 1], channels[i], k)
            for i in reversed(range(config.num_encoders))
        )
        self.predict = ConvLayer(base, 1, kernel_size=1, relu=False)

    def forward(self, voxel: Tensor, state: RecurrentState = None) -> ReconOutput:
        voxel = check_voxel(voxel, self.num_bins)
        _, _, height, width = voxel.shape
        multiple = self.config.pad_multiple
        pad_h, pad_w = -height % multiple, -width % multiple
        x = F.pad(voxel, (0, pad_w, 0, pad_h)) if pad_h or pad_w else voxel
        states = self._check_state(state, x)

        head = self.head(x)
        skips = []
        new_states = []
        y = head
        for encoder, cell_state in zip(self.encoders, states, strict=True):
            y, new_state = encoder(y, cell_state)
            skips.append(y)
            new_states.append(new_state)
        y = self.residual(y)
        for decoder, skip in zip(self.decoders, reversed(skips), strict=True):
            y = decoder(y + skip)
        image = torch.sigmoid(self.predict(y + head))
        return ReconOutput(image[:, :, :height, :width], tuple(new_states))

    def _check_state(self, state: RecurrentState, x: Tensor) -> tuple[object, ...]:
        if state is None:
            return (None,) * self.config.num_encoders
        if not isinstance(state, tuple) or len(state) != self.config.num_encoders:
            raise ShapeError(
                f"e2vid state must be None or a tuple of {self.config.num_encoders} layer "
                f"states, got {type(state).__name__}"
            )
        first = state[0][0] if isinstance(state[0], tuple) else state[0]
        expected = (x.shape[0], x.shape[2] // 2, x.shape[3] // 2)
        got = (first.shape[0], first.shape[2], first.shape[3])
        if got != expected:
            raise ShapeError(
                f"e2vid state is for (N, H/2, W/2) = {got} (after padding), but the voxel "
                f"needs {expected}; start a new stream (state=None) when the size changes"
            )
        return state
