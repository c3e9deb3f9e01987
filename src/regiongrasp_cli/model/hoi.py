"""HOI encoder: geometric-aware blocks that entangle hand tokens with object tokens (Fig. 4b).

Each block runs, on pre-normed hand tokens,
- GA-MHSA: multi-head self-attention over hand tokens, merged with a kNN edge feature over
  the hand patch centres (each hand token's k nearest hand tokens);
- GA-MHCA: multi-head cross-attention (hand queries, object keys/values), merged with a
  cross-kNN edge feature (each hand token's k nearest object patch centres);
their outputs are added to the residual stream together, then a residual MLP follows.
Edge features are PoinTr's geometry-aware ones: [f_j - f_i, f_i] -> linear -> LeakyReLU ->
max over the k neighbours, concatenated with the attention output and merged by a linear.

Shapes: B batch, Gh hand tokens, Go object tokens, C width, K neighbours.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from regiongrasp_cli.model.layers import Attention
from regiongrasp_cli.ops.knn import knn_points


def gather_neighbours(features: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """features (B, N, C), idx (B, M, K) -> (B, M, K, C)."""
    b, m, k = idx.shape
    flat = idx.reshape(b, m * k, 1).expand(-1, -1, features.shape[-1])
    return torch.gather(features, 1, flat).reshape(b, m, k, features.shape[-1])


def edge_features(query: torch.Tensor, reference: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """[f_j - f_i, f_i] for the K neighbours j of each query i.

    query (B, M, C), reference (B, N, C), idx (B, M, K) -> (B, M, K, 2C).
    """
    neighbours = gather_neighbours(reference, idx)  # (B, M, K, C)
    centre = query[:, :, None, :].expand_as(neighbours)
    return torch.cat([neighbours - centre, centre], dim=-1)


def edge_max_naive(edge: nn.Linear, query: torch.Tensor, reference: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Reference: max over neighbours of LeakyReLU(edge([f_j - f_i, f_i])) -> (B, M, C)."""
    return F.leaky_relu(edge(edge_features(query, reference, idx)), 0.2).max(dim=2).values


def edge_max(edge: nn.Linear, query: torch.Tensor, reference: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """The same as `edge_max_naive`, without building the (B, M, K, 2C) tensor.

    W [f_j - f_i, f_i] + b = W_n f_j + (W_c - W_n) f_i + b, so the linear map runs once per
    token, and since LeakyReLU is increasing, max_j LeakyReLU(u_j + v) = LeakyReLU(max_j u_j + v).
    """
    c = query.shape[-1]
    w_n, w_c = edge.weight[:, :c], edge.weight[:, c:]
    u = reference @ w_n.T  # (B, N, C)
    v = query @ (w_c - w_n).T + edge.bias  # (B, M, C)
    return F.leaky_relu(gather_neighbours(u, idx).max(dim=2).values + v, 0.2)


class GeometricAttention(nn.Module):
    """Attention merged with a kNN edge feature: GA-MHSA (context None) or GA-MHCA."""

    def __init__(self, width: int, heads: int):
        super().__init__()
        self.attn = Attention(width, heads)
        self.edge = nn.Linear(2 * width, width)
        self.merge = nn.Linear(2 * width, width)

    def forward(self, x: torch.Tensor, knn_idx: torch.Tensor, context: torch.Tensor | None = None) -> torch.Tensor:
        """x (B, M, C) queries; knn_idx (B, M, K) into the context tokens (x itself if None)."""
        reference = x if context is None else context
        semantic = self.attn(x, context)  # (B, M, C)
        geometric = edge_max(self.edge, x, reference, knn_idx)  # (B, M, C)
        return self.merge(torch.cat([semantic, geometric], dim=-1))


class HOIBlock(nn.Module):
    def __init__(self, width: int, heads: int, mlp_ratio: float = 4.0):
        super().__init__()
        self.norm_hand = nn.LayerNorm(width)
        self.norm_obj = nn.LayerNorm(width)
        self.self_attn = GeometricAttention(width, heads)
        self.cross_attn = GeometricAttention(width, heads)
        self.norm_mlp = nn.LayerNorm(width)
        hidden = int(width * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Linear(hidden, width))

    def forward(self, hand: torch.Tensor, obj: torch.Tensor, self_idx: torch.Tensor, cross_idx: torch.Tensor) -> torch.Tensor:
        """hand (B, Gh, C), obj (B, Go, C), self_idx / cross_idx (B, Gh, K) -> (B, Gh, C)."""
        h = self.norm_hand(hand)
        o = self.norm_obj(obj)
        hand = hand + self.self_attn(h, self_idx) + self.cross_attn(h, cross_idx, context=o)
        return hand + self.mlp(self.norm_mlp(hand))


class HOIEncoder(nn.Module):
    """B_hoi geometric-aware blocks over hand tokens, then LayerNorm, max-pool, project -> f_I."""

    def __init__(self, width: int, blocks: int = 3, heads: int = 6, k: int = 8, mlp_ratio: float = 4.0,
                 out_dim: int = 1024, input_scale: float = 10.0):
        super().__init__()
        self.k = k
        self.input_scale = input_scale
        self.hand_pos = nn.Sequential(nn.Linear(3, 128), nn.GELU(), nn.Linear(128, width))
        self.obj_pos = nn.Sequential(nn.Linear(3, 128), nn.GELU(), nn.Linear(128, width))
        self.blocks = nn.ModuleList(HOIBlock(width, heads, mlp_ratio) for _ in range(blocks))
        self.norm = nn.LayerNorm(width)
        self.out = nn.Linear(width, out_dim)

    def forward(self, hand: torch.Tensor, hand_centers: torch.Tensor, obj: torch.Tensor, obj_centers: torch.Tensor) -> torch.Tensor:
        """hand (B, Gh, C) at hand_centers (B, Gh, 3); obj (B, Go, C) at obj_centers (B, Go, 3)
        -> f_I (B, out_dim). Both sets of centres are in the same (object-centred) frame."""
        k_self = min(self.k, hand.shape[1])
        k_cross = min(self.k, obj.shape[1])
        self_idx = knn_points(hand_centers, hand_centers, k_self).idx  # (B, Gh, K)
        cross_idx = knn_points(hand_centers, obj_centers, k_cross).idx  # (B, Gh, K)
        # Positions enter both streams so attention sees where hand and object tokens lie.
        hand = hand + self.hand_pos(hand_centers * self.input_scale)
        obj = obj + self.obj_pos(obj_centers * self.input_scale)
        for block in self.blocks:
            hand = block(hand, obj, self_idx, cross_idx)
        return self.out(self.norm(hand).max(dim=1).values)
