"""The numpy and torch tangent-plane distances are twins: same numbers, and both the brute force's."""

from __future__ import annotations

import numpy as np
import torch
import trimesh
from scipy.spatial import cKDTree

from regiongrasp_cli.geometry.tangent import tangent_plane_distance, tangent_plane_distance_torch

from tests.geometry.reference import tangent_plane_distance_reference


def test_twins_agree_with_the_brute_force():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    points, normals = np.asarray(sphere.vertices), np.asarray(sphere.vertex_normals)
    rng = np.random.default_rng(0)
    queries = rng.uniform(-0.07, 0.07, (2, 300, 3))
    signed, nearest = tangent_plane_distance(queries, cKDTree(points), points, normals)
    t = tangent_plane_distance_torch(torch.tensor(queries), torch.tensor(points)[None].expand(2, -1, -1),
                                     torch.tensor(normals)[None].expand(2, -1, -1))
    np.testing.assert_allclose(t.numpy(), signed, atol=1e-12)
    for m in range(2):
        np.testing.assert_allclose(signed[m], tangent_plane_distance_reference(queries[m], points, normals), atol=1e-12)
    assert nearest.shape == (2, 300) and (signed < 0).any() and (signed > 0).any()


def test_torch_twin_is_differentiable_in_the_queries():
    points = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]], dtype=torch.float64)
    normals = torch.tensor([[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]], dtype=torch.float64)
    q = torch.tensor([[[0.1, 0.0, -0.2]]], dtype=torch.float64, requires_grad=True)
    d = tangent_plane_distance_torch(q, points, normals)
    d.sum().backward()
    assert torch.allclose(d, torch.tensor([[-0.2]], dtype=torch.float64))
    assert torch.allclose(q.grad, torch.tensor([[[0.0, 0.0, 1.0]]], dtype=torch.float64))
