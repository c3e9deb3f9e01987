"""The penetration term against a plane whose depth is known."""

from __future__ import annotations

import torch

from regiongrasp_cli.model.losses import penetration_loss, point_penetration


def _plane(n: int = 21) -> tuple[torch.Tensor, torch.Tensor]:
    """A 10 cm square of the plane z = 0 sampled on a grid, normals +z: (1, n*n, 3) x 2."""
    g = torch.linspace(-0.05, 0.05, n)
    xy = torch.cartesian_prod(g, g)
    points = torch.cat([xy, torch.zeros(len(xy), 1)], dim=1)[None]
    return points, torch.tensor([0.0, 0.0, 1.0]).expand_as(points).contiguous()


def test_depth_below_plane_and_zero_above():
    points, normals = _plane()
    verts = torch.tensor([[[0.01, 0.0, -0.003], [0.0, 0.02, 0.002], [0.0, 0.0, 0.0]]])
    depth = point_penetration(verts, points, normals)
    torch.testing.assert_close(depth, torch.tensor([[0.003, 0.0, 0.0]]))


def test_gradient_pushes_vertices_out():
    points, normals = _plane()
    verts = torch.tensor([[[0.01, 0.01, -0.004], [0.0, 0.0, -0.001]]], requires_grad=True)
    penetration_loss(verts, points, normals).backward()
    assert torch.all(verts.grad[..., 2] < 0)  # descending the loss raises z: out of the object
    torch.testing.assert_close(verts.grad[..., :2], torch.zeros(1, 2, 2))
