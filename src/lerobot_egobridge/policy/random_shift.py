"""Random shift of training images (pad, then crop back at a random offset), the transformer backbone's
``image_shift`` option.

A policy cloned from a few dozen demos sees each camera view only from the demos' exact poses; in closed
loop the arms drift a little and the frames with them. Shifting every training frame by a few pixels
(replicate padding, one offset per image, as DrQ does) is the usual remedy for such small-data image
overfitting; whether it helps here is measured in docs/benchmarks.md. Acting is never shifted: the module
is the identity in eval mode, and it runs in the model, so the frame cache (which refuses random dataset
transforms) keeps working.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F


class RandomShift(nn.Module):
    """Shift each image of a (B, C, H, W) batch by up to ``pixels`` in x and y, independently, while training."""

    def __init__(self, pixels: int):
        super().__init__()
        if pixels < 0:
            raise ValueError(f"the shift is a number of pixels >= 0, got {pixels}")
        self.pixels = pixels

    def forward(self, images: Tensor) -> Tensor:
        if not self.training or self.pixels == 0:
            return images
        b, _, h, w = images.shape
        p = self.pixels
        padded = F.pad(images, (p, p, p, p), mode="replicate")
        dy, dx = torch.randint(0, 2 * p + 1, (2, b, 1, 1), device=images.device)
        rows = (torch.arange(h, device=images.device).view(1, h, 1) + dy).expand(b, h, w)
        cols = (torch.arange(w, device=images.device).view(1, 1, w) + dx).expand(b, h, w)
        batch = torch.arange(b, device=images.device).view(b, 1, 1).expand(b, h, w)
        return padded.permute(0, 2, 3, 1)[batch, rows, cols].permute(0, 3, 1, 2).contiguous()
