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


def test_pose_prior_is_zero_inside_the_limits_and_grows_outside():
    from regiongrasp_cli.model.losses import pose_prior

    axes = torch.eye(3).expand(15, 3, 3)
    limits = torch.tensor([-0.5, 0.5]).expand(15, 3, 2)
    inside = torch.full((2, 45), 0.2)
    assert torch.equal(pose_prior(inside, axes, limits), torch.zeros(2))
    out = inside.clone()
    out[0, 0] = 0.9  # joint 1, flexion 0.4 rad past its limit
    out[1, 44] = -1.5  # joint 15, twist 1.0 rad below
    assert torch.allclose(pose_prior(out, axes, limits), torch.tensor([0.4, 1.0]), atol=1e-6)
    betas = torch.tensor([[1.0, -1.5], [3.0, -4.0]])  # within 2 sd; 1 and 2 beyond
    assert torch.allclose(pose_prior(inside, axes, limits, betas), torch.tensor([0.0, 1.0 + 4.0]))
    out.requires_grad_(True)
    pose_prior(out, axes, limits).sum().backward()
    assert out.grad[0, 0] > 0 and out.grad[1, 44] < 0 and out.grad[0, 1] == 0


def test_finger_contact_distance_takes_the_two_closest_fingers():
    from regiongrasp_cli.model.losses import finger_contact_distance

    points, _ = _plane()  # z = 0
    verts = torch.zeros(1, 8, 3)
    verts[0, :, 2] = torch.tensor([0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08])
    tips = [torch.tensor([0, 7]), torch.tensor([2]), torch.tensor([3, 4]), torch.tensor([6])]  # 1, 3, 4, 7 cm
    d = finger_contact_distance(verts.requires_grad_(True), points, tips)
    assert torch.allclose(d, torch.tensor([0.02]), atol=1e-6)  # mean of 1 and 3 cm
    d.sum().backward()
    assert verts.grad[0, 0, 2] > 0 and verts.grad[0, 2, 2] > 0 and verts.grad[0, 3, 2] == 0
