import math

import pytest
import torch

from regiongrasp_cli.ops.fps import farthest_point_indices, farthest_point_sample, farthest_point_sample_naive
from regiongrasp_cli.ops.knn import knn_points, knn_points_naive
from regiongrasp_cli.ops.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    matrix_to_rotation_6d,
    rotation_6d_to_matrix,
)
from regiongrasp_cli.points.patches import group_patches


def test_fps_matches_the_naive_reference():
    points = torch.rand(2, 300, 3, generator=torch.Generator().manual_seed(0))
    assert torch.equal(farthest_point_sample(points, 40), farthest_point_sample_naive(points, 40))


def test_numpy_fps_picks_what_torch_picks():
    g = torch.Generator().manual_seed(3)
    for n, k in ((300, 64), (65, 64), (40, 1)):
        cloud = torch.rand(n, 3, generator=g, dtype=torch.float64)
        cloud[::7] = torch.round(cloud[::7] * 20) / 20  # repeated distances: ties
        want = farthest_point_sample(cloud[None], k, 5 % n)[0].numpy()
        assert (farthest_point_indices(cloud.numpy(), k, 5 % n) == want).all()
    with pytest.raises(ValueError):
        farthest_point_indices(torch.rand(10, 3).double().numpy(), 11)


def test_fps_rejects_bad_sizes():
    with pytest.raises(ValueError):
        farthest_point_sample(torch.rand(1, 10, 3), 11)


def test_knn_matches_the_naive_reference():
    g = torch.Generator().manual_seed(1)
    query, points = torch.rand(2, 50, 3, generator=g), torch.rand(2, 400, 3, generator=g)
    fast, naive = knn_points(query, points, 8), knn_points_naive(query, points, 8)
    assert torch.equal(fast.idx, naive.idx)
    torch.testing.assert_close(fast.dists, naive.dists, atol=1e-6, rtol=1e-5)


def test_patches_shapes_and_recentring():
    points = torch.rand(3, 2048, 3, generator=torch.Generator().manual_seed(2))
    p = group_patches(points, 128, 32)
    assert p.centers.shape == (3, 128, 3) and p.idx.shape == (3, 128, 32)
    assert p.neighborhoods.shape == (3, 128, 32, 3)
    # The nearest point of each patch is its centre itself, at offset zero.
    assert torch.equal(p.idx[..., 0], p.center_idx)
    assert p.neighborhoods[:, :, 0].abs().max() == 0


def test_rotation_round_trips_and_known_values():
    g = torch.Generator().manual_seed(3)
    aa = torch.randn(500, 3, generator=g)
    aa = aa / aa.norm(dim=-1, keepdim=True) * torch.rand(500, 1, generator=g) * (math.pi - 1e-3)
    R = axis_angle_to_matrix(aa)
    torch.testing.assert_close(R @ R.transpose(-1, -2), torch.eye(3).expand(500, 3, 3), atol=1e-5, rtol=0)
    torch.testing.assert_close(matrix_to_axis_angle(R), aa, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(rotation_6d_to_matrix(matrix_to_rotation_6d(R)), R, atol=1e-5, rtol=0)
    quarter = axis_angle_to_matrix(torch.tensor([0.0, 0.0, math.pi / 2]))
    torch.testing.assert_close(quarter @ torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 1.0, 0.0]), atol=1e-6, rtol=0)


def test_rotation_gradients_are_finite_at_zero():
    aa = torch.zeros(4, 3, requires_grad=True)
    axis_angle_to_matrix(aa).sum().backward()
    assert torch.isfinite(aa.grad).all()
    R = torch.eye(3).repeat(4, 1, 1).requires_grad_(True)
    matrix_to_axis_angle(R).sum().backward()
    assert torch.isfinite(R.grad).all()
