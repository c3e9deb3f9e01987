"""Condition Region Encoder: O-Enc tokens x region mask -> the condition vector z_c."""

from __future__ import annotations

import torch
from torch import nn


def masked_max(tokens: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Max over the tokens where `mask` is True; a row with no True pools to zeros.

    tokens (B, G, C), mask (B, G) bool -> (B, C). The empty case is the region-agnostic
    baseline (`generate` with the region mask removed): without it the pool is -inf.
    """
    fill = torch.finfo(tokens.dtype).min
    pooled = tokens.masked_fill(~mask[..., None], fill).max(dim=1).values
    return torch.where(mask.any(dim=1, keepdim=True), pooled, torch.zeros_like(pooled))


def _token_mlp(widths: tuple[int, ...]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(widths) - 1):
        layers += [nn.Linear(widths[i], widths[i + 1]), nn.LayerNorm(widths[i + 1]), nn.LeakyReLU(0.2)]
    return nn.Sequential(*layers)


class ConditionRegionEncoder(nn.Module):
    """Region tokens and non-region tokens each through their own per-token MLP, max-pooled
    within their set, concatenated and projected to z_c.

    The paper multiplies tokens by the binary mask; pooling within each set (a masked max) is
    the same idea without the zeros of the other set leaking into the max.
    """

    def __init__(self, in_width: int, hidden: tuple[int, ...] = (1024, 1024), z_dim: int = 1024):
        super().__init__()
        self.region_mlp = _token_mlp((in_width, *hidden))
        self.other_mlp = _token_mlp((in_width, *hidden))
        self.proj = nn.Linear(2 * hidden[-1], z_dim)

    def forward(self, tokens: torch.Tensor, region_mask: torch.Tensor) -> torch.Tensor:
        """tokens (B, G, C), region_mask (B, G) bool (True = region patch) -> z_c (B, z_dim)."""
        region = masked_max(self.region_mlp(tokens), region_mask)
        other = masked_max(self.other_mlp(tokens), ~region_mask)
        return self.proj(torch.cat([region, other], dim=-1))
