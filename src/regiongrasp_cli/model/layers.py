"""Building blocks shared by every encoder: patch tokenizer, positional embedding, pre-norm blocks.

Shapes: B batch, G patches, S points per patch, C token width.
Norms are LayerNorm throughout, so train and eval modes compute the same function (the
reference code's BatchNorm-held-in-eval defect cannot happen here).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class MiniPointNet(nn.Module):
    """Point-MAE's patch embedding: shared MLP, max-pool, concat back, shared MLP, max-pool.

    With local=(128, 256), global_=(512,), width=384 it is the paper's 3-128-256 / 512-512-384.
    """

    def __init__(self, width: int, local: tuple[int, ...] = (128, 256), global_: tuple[int, ...] = (512,), in_dim: int = 3):
        super().__init__()
        if not local:
            raise ValueError("local widths must not be empty")
        self.first = _mlp((in_dim, *local))
        self.second = _mlp((2 * local[-1], *global_, width))

    def forward(self, neighborhoods: torch.Tensor) -> torch.Tensor:
        """(B, G, S, D) patch points (relative to their centre) -> (B, G, C) tokens."""
        x = self.first(neighborhoods)  # (B, G, S, L)
        pooled = x.max(dim=2, keepdim=True).values  # (B, G, 1, L)
        x = torch.cat([pooled.expand_as(x), x], dim=-1)  # (B, G, S, 2L)
        return self.second(x).max(dim=2).values  # (B, G, C)


def _mlp(widths: tuple[int, ...]) -> nn.Sequential:
    """Linear layers with LayerNorm + ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i in range(len(widths) - 1):
        linear = nn.Linear(widths[i], widths[i + 1])
        nn.init.zeros_(linear.bias)  # so small inputs (metres) are not drowned by random biases
        layers.append(linear)
        if i < len(widths) - 2:
            layers += [nn.LayerNorm(widths[i + 1]), nn.ReLU()]
    return nn.Sequential(*layers)


class PositionEmbedding(nn.Module):
    """MLP 3 -> hidden -> GELU -> C on patch centres (added before every block)."""

    def __init__(self, width: int, hidden: int = 128):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(3, hidden), nn.GELU(), nn.Linear(hidden, width))

    def forward(self, centers: torch.Tensor) -> torch.Tensor:
        """(B, G, 3) -> (B, G, C)."""
        return self.net(centers)


def drop_path(x: torch.Tensor, prob: float, training: bool) -> torch.Tensor:
    """Stochastic depth per sample. Draws from torch's global RNG, which the trainer seeds and
    saves in every checkpoint; a no-op in eval mode or with prob 0."""
    if prob <= 0.0 or not training:
        return x
    keep = 1.0 - prob
    mask = torch.empty((x.shape[0],) + (1,) * (x.dim() - 1), dtype=x.dtype, device=x.device).bernoulli_(keep)
    return x * mask / keep


class Attention(nn.Module):
    """Multi-head attention; keys/values default to the queries (self-attention)."""

    def __init__(self, width: int, heads: int):
        super().__init__()
        if width % heads:
            raise ValueError(f"width {width} is not divisible by heads {heads}")
        self.heads = heads
        self.q = nn.Linear(width, width)
        self.kv = nn.Linear(width, 2 * width)
        self.proj = nn.Linear(width, width)

    def forward(self, x: torch.Tensor, context: torch.Tensor | None = None) -> torch.Tensor:
        """x (B, M, C) queries, context (B, N, C) keys/values -> (B, M, C)."""
        context = x if context is None else context
        b, m, c = x.shape
        h = self.heads
        q = self.q(x).view(b, m, h, c // h).transpose(1, 2)  # (B, h, M, c/h)
        k, v = self.kv(context).view(b, context.shape[1], 2, h, c // h).permute(2, 0, 3, 1, 4)
        out = F.scaled_dot_product_attention(q, k, v)  # (B, h, M, c/h)
        return self.proj(out.transpose(1, 2).reshape(b, m, c))


class Block(nn.Module):
    """Pre-norm transformer block: x + Attn(LN x), then x + MLP(LN x)."""

    def __init__(self, width: int, heads: int, mlp_ratio: float = 4.0, drop_path: float = 0.0):
        super().__init__()
        self.norm1 = nn.LayerNorm(width)
        self.attn = Attention(width, heads)
        self.norm2 = nn.LayerNorm(width)
        hidden = int(width * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Linear(hidden, width))
        self.drop_path = drop_path

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, G, C) -> (B, G, C)."""
        x = x + drop_path(self.attn(self.norm1(x)), self.drop_path, self.training)
        return x + drop_path(self.mlp(self.norm2(x)), self.drop_path, self.training)


class Transformer(nn.Module):
    """`depth` blocks, the positional embedding added before each, a final LayerNorm."""

    def __init__(self, width: int, depth: int, heads: int, mlp_ratio: float = 4.0, drop_path: float = 0.0):
        super().__init__()
        rates = torch.linspace(0.0, drop_path, depth).tolist() if depth > 1 else [drop_path] * depth
        self.blocks = nn.ModuleList(Block(width, heads, mlp_ratio, r) for r in rates)
        self.norm = nn.LayerNorm(width)

    def forward(self, x: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        """x, pos (B, G, C) -> (B, G, C)."""
        for block in self.blocks:
            x = block(x + pos)
        return self.norm(x)


class PointNetEncoder(nn.Module):
    """Plain PointNet: per-point MLP and a global max-pool (the paper's Table 3 baseline)."""

    def __init__(self, in_dim: int, widths: tuple[int, ...], out_dim: int):
        super().__init__()
        self.net = _mlp((in_dim, *widths, out_dim))

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """(B, N, D) -> (B, out_dim)."""
        return self.net(points).max(dim=1).values
