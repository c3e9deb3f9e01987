"""Tangent-plane distance: how far points lie from a surface known only as a cloud with
normals, judged against the tangent plane of each point's nearest cloud point.

For a query v whose nearest cloud point is p (outward unit normal n), the distance is
(v - p) . n: negative below the plane (inside), positive above it. It needs no mesh, so
it serves where only the object's resampled cloud is at hand.

Two twins, the same definition:
- `tangent_plane_distance`: numpy, nearest points from a scipy cKDTree (the screen of
  sampled grasps, and its overlap test with the roles swapped: cloud points against the
  hand's vertices);
- `tangent_plane_distance_torch`: torch, nearest points from `torch.cdist` picked without
  gradient, differentiable in the queries (the training losses need autograd).
tests/geometry/test_tangent.py checks that they agree.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # torch is imported where it is used: the numpy callers need not load it
    import torch


def tangent_plane_distance(queries: np.ndarray, tree, points: np.ndarray, normals: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """queries (M, V, 3); tree a scipy cKDTree over points (N, 3); normals (N, 3) -> the
    signed distance of each query to the tangent plane of its nearest cloud point (M, V),
    and that point's index (M, V)."""
    flat = queries.reshape(-1, 3)
    nearest = tree.query(flat)[1]
    signed = np.einsum("ij,ij->i", flat - points[nearest], normals[nearest])
    return signed.reshape(queries.shape[:2]), nearest.reshape(queries.shape[:2])


def tangent_plane_distance_torch(queries: "torch.Tensor", points: "torch.Tensor", normals: "torch.Tensor"
                                 ) -> "torch.Tensor":
    """queries (B, V, 3), points (B, N, 3), normals (B, N, 3) outward unit -> (B, V) signed
    distance of each query to the tangent plane of its nearest cloud point. The nearest point
    is picked without gradient; the distance is differentiable in the queries."""
    import torch

    with torch.no_grad():
        nearest = torch.cdist(queries, points).argmin(dim=-1)  # (B, V)
    index = nearest[..., None].expand(-1, -1, 3)
    p = torch.gather(points, 1, index)
    n = torch.gather(normals, 1, index)
    return ((queries - p) * n).sum(dim=-1)
