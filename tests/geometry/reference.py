"""Plain reference versions of the geometry package's fast kernels (tests only)."""

from __future__ import annotations

import numpy as np
import torch


def vertex_normals_reference(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """The same as `geometry.normals.vertex_normals_torch`, written plainly: (B, V, 3), (F, 3) -> (B, V, 3)."""
    tri = vertices[:, faces]  # (B, F, 3, 3)
    fn = torch.cross(tri[:, :, 1] - tri[:, :, 0], tri[:, :, 2] - tri[:, :, 0], dim=-1)  # (B, F, 3)
    vn = torch.zeros_like(vertices)
    for k in range(3):
        vn = vn.index_add(1, faces[:, k], fn)
    return torch.nn.functional.normalize(vn, dim=-1, eps=1e-12)


def tangent_plane_distance_reference(queries: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """The tangent-plane distance by brute force, one query at a time: (V, 3), (N, 3) x 2 -> (V,)."""
    out = np.empty(len(queries))
    for i, q in enumerate(queries):
        j = int(np.argmin(((points - q) ** 2).sum(1)))
        out[i] = float((q - points[j]) @ normals[j])
    return out
