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
        offsets = torch.randint(0, 2 * p + 1, (b, 2)).tolist()  # (dy, dx) per image
        return torch.stack([padded[i, :, dy : dy + h, dx : dx + w] for i, (dy, dx) in enumerate(offsets)])
