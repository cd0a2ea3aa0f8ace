"""Building blocks of the reconstruction nets: a conv layer, a residual block, ConvLSTM and
ConvGRU cells.

The recurrent cells are pure in their state: ``cell(x, state) -> new_state``; the state is
returned, never stored on the module. A ``None`` state means zeros (the start of a stream).

Glossary: ``N`` batch, ``C`` channels, ``H``, ``W`` rows and columns.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

LSTMState = tuple[Tensor, Tensor]
"""A ConvLSTM state ``(hidden, cell)``, each ``(N, C, H, W)`` float32."""


class ConvLayer(nn.Module):
    """A 2-D convolution ("same" padding) followed by a ReLU (or nothing).

    Args:
        in_channels: input channels ``C_in``.
        out_channels: output channels ``C_out``.
        kernel_size: odd kernel size; padding is ``kernel_size // 2``.
        stride: 1 keeps the size, 2 halves it (rounding up).
        relu: apply a ReLU after the convolution.

    Shapes: ``(N, C_in, H, W) -> (N, C_out, H / stride, W / stride)``.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        *,
        kernel_size: int = 3,
        stride: int = 1,
        relu: bool = True,
    ) -> None:
        super().__init__()
        self.conv = nn.Conv2d(
            in_channels, out_channels, kernel_size, stride=stride, padding=kernel_size // 2
        )
        self.relu = relu

    def forward(self, x: Tensor) -> Tensor:
        y = self.conv(x)
        return torch.relu(y) if self.relu else y


class ResidualBlock(nn.Module):
    """Two 3x3 convolutions with a ReLU between them, plus the input: ``relu(x + f(x))``.

    Shapes: ``(N, C, H, W) -> (N, C, H, W)``.
    """

    def __init__(self, channels: int, *, kernel_size: int = 3) -> None:
        super().__init__()
        self.conv1 = ConvLayer(channels, channels, kernel_size=kernel_size, relu=True)
        self.conv2 = ConvLayer(channels, channels, kernel_size=kernel_size, relu=False)

    def forward(self, x: Tensor) -> Tensor:
        return torch.relu(x + self.conv2(self.conv1(x)))


def zero_state(x: Tensor, channels: int) -> Tensor:
    """A zero ``(N, channels, H, W)`` state in ``x``'s dtype, device and memory format: a
    channels-last input keeps the whole recurrence channels-last (oneDNN's fast path)."""
    zeros = x.new_zeros(x.shape[0], channels, *x.shape[2:])
    if x.dim() == 4 and x.is_contiguous(memory_format=torch.channels_last) and x.shape[1] > 1:
        return zeros.contiguous(memory_format=torch.channels_last)
    return zeros


class ConvLSTMCell(nn.Module):
    """A convolutional LSTM cell (Shi et al., 2015), without peephole connections.

    One convolution of ``[x, h]`` gives the input, forget, output and candidate gates;
    ``c' = f * c + i * tanh(g)``, ``h' = o * tanh(c')``.

    Args:
        input_channels: channels of ``x``.
        hidden_channels: channels of ``h`` and ``c``.
        kernel_size: odd kernel of the gate convolution.

    Shapes: ``x`` ``(N, C_in, H, W)``, state ``(h, c)`` each ``(N, C_h, H, W)`` or None
    (zeros); returns the new ``(h, c)``; the layer's output is ``h``.
    """

    def __init__(self, input_channels: int, hidden_channels: int, *, kernel_size: int = 3) -> None:
        super().__init__()
        self.hidden_channels = hidden_channels
        self.gates = nn.Conv2d(
            input_channels + hidden_channels,
            4 * hidden_channels,
            kernel_size,
            padding=kernel_size // 2,
        )

    def forward(self, x: Tensor, state: LSTMState | None) -> LSTMState:
        if state is None:
            zeros = zero_state(x, self.hidden_channels)
            state = (zeros, zeros)
        hidden, cell = state
        gates = self.gates(torch.cat([x, hidden], dim=1))  # (N, 4 C_h, H, W)
        in_gate, forget_gate, out_gate, candidate = gates.chunk(4, dim=1)
        cell = torch.sigmoid(forget_gate) * cell + torch.sigmoid(in_gate) * torch.tanh(candidate)
        hidden = torch.sigmoid(out_gate) * torch.tanh(cell)
        return hidden, cell


class ConvGRUCell(nn.Module):
    """A convolutional GRU cell (Ballas et al., 2016).

    ``z, r = sigmoid(conv([x, h]))`` (one convolution gives both gates),
    ``n = tanh(conv([x, r * h]))``, ``h' = (1 - z) * h + z * n``.

    Args:
        input_channels: channels of ``x``.
        hidden_channels: channels of ``h``.
        kernel_size: odd kernel of the gate convolutions.

    Shapes: ``x`` ``(N, C_in, H, W)``, state ``h`` ``(N, C_h, H, W)`` or None (zeros);
    returns the new ``h``, which is also the layer's output.
    """

    def __init__(self, input_channels: int, hidden_channels: int, *, kernel_size: int = 3) -> None:
        super().__init__()
        self.hidden_channels = hidden_channels
        padding = kernel_size // 2
        channels = input_channels + hidden_channels
        self.gates = nn.Conv2d(channels, 2 * hidden_channels, kernel_size, padding=padding)
        self.candidate = nn.Conv2d(channels, hidden_channels, kernel_size, padding=padding)

    def forward(self, x: Tensor, state: Tensor | None) -> Tensor:
        if state is None:
            state = zero_state(x, self.hidden_channels)
        update, reset = torch.sigmoid(self.gates(torch.cat([x, state], dim=1))).chunk(2, dim=1)
        candidate = torch.tanh(self.candidate(torch.cat([x, reset * state], dim=1)))
        # lerp: state + update * (candidate - state) in one pass over memory
        return torch.lerp(state, candidate, update)


def recurrent_cell(
    kind: str, input_channels: int, hidden_channels: int, *, kernel_size: int
) -> ConvLSTMCell | ConvGRUCell:
    """A ``"convlstm"`` or ``"convgru"`` cell.

    Raises:
        ValueError: an unknown ``kind``.
    """
    if kind == "convlstm":
        return ConvLSTMCell(input_channels, hidden_channels, kernel_size=kernel_size)
    if kind == "convgru":
        return ConvGRUCell(input_channels, hidden_channels, kernel_size=kernel_size)
    raise ValueError(f"recurrent cell must be 'convlstm' or 'convgru', got {kind!r}")
