"""A CPU-sized image trunk, the ``image_encoder="small_conv"`` option of both backbones.

ResNet-18 costs ~540 ms fwd + bwd for 32 frames at 84x84 on 2 cores; this trunk (~0.1 M
parameters) costs ~35 ms, which is what lets a policy learn on a laptop-class CPU.
"""

from __future__ import annotations

from torch import nn


class SmallConvTrunk(nn.Sequential):
    """Three stride-2 convolutions and one stride-1, GroupNorm + ReLU: a 96x96 frame becomes a
    12x12 map of ``channels[-1]`` features (stride 8, like a shallow ResNet stage)."""

    def __init__(self, channels: tuple[int, ...] = (32, 64, 64, 64)):
        layers: list[nn.Module] = []
        c_in = 3
        for i, c in enumerate(channels):
            kernel, stride = (5, 2) if i == 0 else (3, 2 if i < 3 else 1)
            layers += [nn.Conv2d(c_in, c, kernel, stride, padding=kernel // 2), nn.GroupNorm(8, c), nn.ReLU()]
            c_in = c
        super().__init__(*layers)
        self.out_channels = c_in
