"""O-Enc and H-Enc: patch tokens -> transformer-enhanced tokens (the same module, two configs)."""

from __future__ import annotations

import torch
from torch import nn

from regiongrasp_cli.model.layers import MiniPointNet, PositionEmbedding, Transformer


class PointEncoder(nn.Module):
    """Mini-PointNet tokens + positional embedding of the centres -> `depth` pre-norm blocks.

    Used as O-Enc (object patches) and as H-Enc (hand-vertex patches). During Point-MAE
    pretraining it sees only the visible patches: the caller passes those.
    """

    def __init__(
        self,
        width: int = 384,
        depth: int = 6,
        heads: int = 6,
        mlp_ratio: float = 4.0,
        drop_path: float = 0.0,
        pos_hidden: int = 128,
        tokenizer_local: tuple[int, ...] = (128, 256),
        tokenizer_global: tuple[int, ...] = (512,),
        input_scale: float = 10.0,
    ):
        super().__init__()
        self.width = width
        self.input_scale = input_scale
        self.tokenizer = MiniPointNet(width, tokenizer_local, tokenizer_global)
        self.pos_embed = PositionEmbedding(width, pos_hidden)
        self.transformer = Transformer(width, depth, heads, mlp_ratio, drop_path)

    def forward(self, neighborhoods: torch.Tensor, centers: torch.Tensor) -> torch.Tensor:
        """neighborhoods (B, G, S, 3) relative to centres (B, G, 3), metres -> tokens (B, G, C).

        Coordinates are multiplied by `input_scale` first (10: a 10 cm object spans about one
        unit, the scale Point-MAE's layers were designed for)."""
        s = self.input_scale
        return self.transformer(self.tokenizer(neighborhoods * s), self.pos_embed(centers * s))
