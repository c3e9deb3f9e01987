"""Point-MAE pretraining of O-Enc: random patch masking, a shallower decoder, Chamfer-L2.

Shapes: B batch, G patches, Gv visible, Gm masked, S points per patch, C width.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from regiongrasp_cli.model.encoders import PointEncoder
from regiongrasp_cli.model.layers import PositionEmbedding, Transformer
from regiongrasp_cli.model.losses import chamfer_l2


def random_patch_mask(batch: int, num_patches: int, ratio: float, generator: torch.Generator | None = None,
                      device: torch.device | str = "cpu") -> torch.Tensor:
    """Exactly round(ratio * G) masked patches per cloud, chosen uniformly.

    Returns (B, G) bool, True = masked. `generator` makes it reproducible.
    """
    if not 0.0 < ratio < 1.0:
        raise ValueError(f"mask ratio must be in (0, 1), got {ratio}")
    num_masked = int(round(ratio * num_patches))
    num_masked = min(max(num_masked, 1), num_patches - 1)
    scores = torch.rand(batch, num_patches, generator=generator, device=device)
    order = scores.argsort(dim=1)
    mask = torch.zeros(batch, num_patches, dtype=torch.bool, device=device)
    mask.scatter_(1, order[:, :num_masked], True)
    return mask


def _select(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Rows of x (B, G, ...) where mask (B, G) is True, same count per row -> (B, G', ...)."""
    b = x.shape[0]
    return x[mask].reshape(b, -1, *x.shape[2:])


@dataclass(frozen=True)
class MAEOutput:
    loss: torch.Tensor  # scalar: mean Chamfer-L2 over masked patches
    pred: torch.Tensor  # (B, Gm, S, 3) predicted masked patches (relative to their centres)
    target: torch.Tensor  # (B, Gm, S, 3)


class PointMAE(nn.Module):
    """The encoder (O-Enc) sees visible patches; the decoder adds mask tokens at the masked
    centres and regresses each masked patch's S points."""

    def __init__(self, encoder: PointEncoder, patch_size: int, decoder_depth: int = 4, decoder_heads: int = 6):
        super().__init__()
        width = encoder.width
        self.encoder = encoder
        self.mask_token = nn.Parameter(torch.zeros(1, 1, width))
        nn.init.trunc_normal_(self.mask_token, std=0.02)
        self.decoder_pos = PositionEmbedding(width)
        self.decoder = Transformer(width, decoder_depth, decoder_heads)
        self.head = nn.Linear(width, patch_size * 3)
        self.patch_size = patch_size

    def forward(self, neighborhoods: torch.Tensor, centers: torch.Tensor, mask: torch.Tensor) -> MAEOutput:
        """neighborhoods (B, G, S, 3), centers (B, G, 3), mask (B, G) bool (True = masked)."""
        b = neighborhoods.shape[0]
        visible = self.encoder(_select(neighborhoods, ~mask), _select(centers, ~mask))  # (B, Gv, C)
        masked_centers = _select(centers, mask)  # (B, Gm, 3)
        gm = masked_centers.shape[1]
        tokens = torch.cat([visible, self.mask_token.expand(b, gm, -1)], dim=1)
        scale = self.encoder.input_scale
        pos = self.decoder_pos(torch.cat([_select(centers, ~mask), masked_centers], dim=1) * scale)
        decoded = self.decoder(tokens, pos)[:, -gm:]  # (B, Gm, C)
        pred = self.head(decoded).reshape(b, gm, self.patch_size, 3) / scale  # metres
        target = _select(neighborhoods, mask)
        # the loss is taken in network units (metres x scale), where it is of order 1e-3..1e-2
        loss = chamfer_l2(pred.reshape(b * gm, -1, 3) * scale, target.reshape(b * gm, -1, 3) * scale).mean()
        return MAEOutput(loss, pred, target)
