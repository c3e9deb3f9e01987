import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.objects.families import make_object
from regiongrasp_cli.geometry.distance import signed_distance
from regiongrasp_cli.objects.sdf import build_sdf_grid, query_sdf

HALF = torch.tensor([0.03, 0.02, 0.01], dtype=torch.float64)  # box half extents


def _box_sdf(p: torch.Tensor) -> torch.Tensor:
    q = p.abs() - HALF
    return q.clamp_min(0).norm(dim=-1) + q.max(dim=-1).values.clamp_max(0)


@pytest.fixture(scope="module")
def sphere_grid():
    return build_sdf_grid(trimesh.creation.icosphere(subdivisions=5, radius=0.04))


@pytest.fixture(scope="module")
def box_grid():
    return build_sdf_grid(trimesh.creation.box(extents=(2 * HALF).tolist()))


def _shell_points(n, radius, width, seed):
    g = torch.Generator().manual_seed(seed)
    d = torch.randn(n, 3, generator=g, dtype=torch.float64)
    d = d / d.norm(dim=1, keepdim=True)
    return d * (radius + (torch.rand(n, 1, generator=g, dtype=torch.float64) * 2 - 1) * width)


def test_sphere_within_a_millimetre_near_the_surface_and_signed(sphere_grid):
    p = _shell_points(20000, 0.04, 0.005, 0)
    exact = p.norm(dim=1) - 0.04
    d = query_sdf(sphere_grid, p)
    assert (d - exact).abs().max() < 1e-3
    clear = exact.abs() > 1e-3  # the icosphere differs from the sphere by < 0.1 mm
    assert torch.equal(torch.sign(d[clear]), torch.sign(exact[clear]))
    assert query_sdf(sphere_grid, torch.zeros(1, 3, dtype=torch.float64)).item() == pytest.approx(-0.04, abs=1e-3)


def test_box_within_a_millimetre_near_the_surface_and_signed(box_grid):
    g = torch.Generator().manual_seed(1)
    p = (torch.rand(50000, 3, generator=g, dtype=torch.float64) * 2 - 1) * (HALF + 0.02)
    exact = _box_sdf(p)
    d = query_sdf(box_grid, p)
    near = exact.abs() < 0.005
    assert near.sum() > 5000
    assert (d - exact)[near].abs().max() < 1e-3
    assert torch.equal(torch.sign(d[exact.abs() > 1e-4]), torch.sign(exact[exact.abs() > 1e-4]))
    assert (d[exact < 0] < 0).all() and (d[exact > 1e-4] > 0).all()


def test_beyond_the_grid_is_positive_and_grows(box_grid):
    far = torch.tensor([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], dtype=torch.float64)
    d = query_sdf(box_grid, far)
    assert (d > 0).all() and d[1] > d[0]
    assert d[0].item() == pytest.approx(1.0 - 0.03, abs=2e-3)


def test_gradient_is_the_outward_normal(sphere_grid):
    p = _shell_points(2000, 0.04, 0.003, 2).requires_grad_(True)
    query_sdf(sphere_grid, p).sum().backward()
    normal = p.detach() / p.detach().norm(dim=1, keepdim=True)
    cos = (p.grad * normal).sum(1) / p.grad.norm(dim=1)
    assert cos.median() > 0.999 and cos.min() > 0.95


def test_dtype_and_shape_follow_the_input(box_grid):
    p = torch.zeros(2, 5, 3, dtype=torch.float32)
    out = query_sdf(box_grid, p)
    assert out.shape == (2, 5) and out.dtype == torch.float32
    assert query_sdf(box_grid, p.double()).dtype == torch.float64
    with pytest.raises(ValueError):
        query_sdf(box_grid, torch.zeros(4, 2))


def test_grid_matches_exact_distance_near_a_mug():
    mug = make_object("mug", 3)
    grid = build_sdf_grid(mug)
    rng = np.random.default_rng(0)
    surface, _ = trimesh.sample.sample_surface(mug, 3000, seed=0)
    p = surface + rng.normal(scale=0.002, size=surface.shape)
    exact = signed_distance(p, mug.vertices, mug.faces, "pseudonormal")
    d = query_sdf(grid, torch.as_tensor(p)).numpy()
    assert np.abs(d - exact).max() < 1e-3
    clear = np.abs(exact) > 1e-3
    assert (np.sign(d[clear]) == np.sign(exact[clear])).mean() == 1.0


def test_fast_query_matches_the_reference_values_and_gradients(box_grid):
    from regiongrasp_cli.objects.sdf import query_sdf_reference

    g = torch.Generator().manual_seed(3)
    p = ((torch.rand(5000, 3, generator=g, dtype=torch.float64) * 2 - 1) * 0.08).requires_grad_(True)
    fast = query_sdf(box_grid, p)
    (grad_fast,) = torch.autograd.grad(fast.sum(), p)
    ref = query_sdf_reference(box_grid, p)
    (grad_ref,) = torch.autograd.grad(ref.sum(), p)
    torch.testing.assert_close(fast, ref, rtol=0, atol=1e-9)
    # gradients differ only on cell faces, where trilinear interpolation has a kink
    assert (grad_fast - grad_ref).abs().max(dim=1).values.lt(1e-6).float().mean() > 0.999


def test_normal_channels_give_the_same_distance_and_outward_normals(sphere_grid):
    from regiongrasp_cli.objects.sdf import query_sdf_normals

    with pytest.raises(ValueError):
        query_sdf_normals(sphere_grid, torch.zeros(1, 1, 3))
    grid = sphere_grid.with_gradient()
    assert grid.with_gradient() is grid and grid.gradient.shape == (3, *grid.values.shape)
    p = _shell_points(3000, 0.04, 0.01, 3).reshape(3, 1000, 3).float()  # (B, Q, 3)
    sd, normal = query_sdf_normals(grid, p)
    assert sd.shape == (3, 1000) and normal.shape == (3, 1000, 3)
    assert torch.allclose(sd, query_sdf(grid, p), atol=1e-6)
    radial = p / p.norm(dim=-1, keepdim=True)
    cos = (normal * radial).sum(-1)
    assert cos.median() > 0.999 and cos.min() > 0.95
    assert torch.allclose(normal.norm(dim=-1), torch.ones(3, 1000), atol=1e-5)


def test_normal_query_beyond_the_grid_is_an_upper_bound_and_differentiable(sphere_grid):
    from regiongrasp_cli.objects.sdf import query_sdf_normals

    p = torch.tensor([[[0.5, 0.0, 0.0]]], requires_grad=True)
    sd, normal = query_sdf_normals(sphere_grid.with_gradient(), p)
    assert sd.item() >= 0.5 - 0.04 - 1e-3
    assert normal[0, 0, 0] > 0.95  # the clamped point's normal still points away from the sphere
    sd.sum().backward()
    assert p.grad[0, 0, 0] > 0.5  # distance grows moving away
