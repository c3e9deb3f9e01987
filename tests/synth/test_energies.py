"""Energy terms and the SDF grid on known geometry (sphere, box)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.synth import energies as E
from regiongrasp_cli.synth.sdf import build_sdf_grid


@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=4, radius=0.04)


@pytest.fixture(scope="module")
def sphere_grid(sphere):
    return build_sdf_grid(sphere.vertices, sphere.faces, pitch=0.004)


def test_sdf_grid_matches_sphere_distance_and_sign(sphere_grid):
    g = torch.Generator().manual_seed(0)
    pts = (torch.rand(1, 500, 3, generator=g) - 0.5) * 0.14  # inside, near and outside the box
    sd, normal = sphere_grid.query(pts)
    exact = pts.norm(dim=-1) - 0.04
    near = exact.abs() < 0.05
    assert (sd - exact)[near].abs().max() < 1.5e-3
    assert ((sd < 0) == (exact < 0))[exact.abs() > 3e-3].all()  # negative inside
    radial = torch.nn.functional.normalize(pts, dim=-1)
    shell = (exact.abs() < 0.01) & (pts.norm(dim=-1) > 0.02)
    assert ((normal * radial).sum(-1)[shell] > 0.95).all()  # outward normals


def test_sdf_grid_outside_box_is_upper_bound_and_differentiable(sphere_grid):
    p = torch.tensor([[[0.5, 0.0, 0.0]]], requires_grad=True)
    sd, _ = sphere_grid.query(p)
    assert sd.item() >= 0.5 - 0.04 - 1e-3
    sd.sum().backward()
    assert p.grad[0, 0, 0] > 0.5  # distance grows moving away


def test_vertex_normals_point_outward_on_sphere(sphere):
    v = torch.tensor(sphere.vertices, dtype=torch.float32)[None]
    n = E.vertex_normals(v, torch.tensor(sphere.faces))
    cos = (n[0] * torch.nn.functional.normalize(v[0], dim=-1)).sum(-1)
    assert cos.min() > 0.99


def test_hand_penetration_counts_only_inside():
    sd = torch.tensor([[0.01, -0.002, -0.003, 0.0]])
    assert torch.allclose(E.hand_penetration(sd), torch.tensor([0.005]))


def test_object_penetration_box_hand():
    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    hv = torch.tensor(trimesh.remesh.subdivide_to_size(box.vertices, box.faces, 0.005)[0], dtype=torch.float32)
    hf = torch.tensor(trimesh.remesh.subdivide_to_size(box.vertices, box.faces, 0.005)[1])
    hn = E.vertex_normals(hv[None], hf)
    inside = torch.tensor([[0.0, 0.0, 0.015]])  # 5 mm under the top face
    outside = torch.tensor([[0.0, 0.0, 0.03]])
    d_in = E.object_penetration(inside, hv[None], hn, radius=0.02)
    d_out = E.object_penetration(outside, hv[None], hn, radius=0.02)
    assert d_out.item() == 0.0
    assert 0.003 < d_in.item() < 0.007


def test_force_closure_zero_for_antipodal_pinch_positive_for_one_side():
    centre = torch.zeros(3)
    pts = torch.tensor([[[0.04, 0, 0], [-0.04, 0, 0]]])
    normals = torch.nn.functional.normalize(pts, dim=-1)
    w = torch.ones(1, 2)
    assert E.force_closure_energy(pts, normals, w, centre, 0.04).item() < 1e-10
    one_side = torch.tensor([[[0.04, 0, 0], [0.04 * np.cos(0.3), 0.04 * np.sin(0.3), 0]]])
    assert E.force_closure_energy(one_side, torch.nn.functional.normalize(one_side, dim=-1), w, centre, 0.04).item() > 1.0


def test_contact_energy_weights_two_closest_fully():
    d = torch.tensor([[0.03, 0.0, 0.01, 0.02]])
    assert torch.allclose(E.contact_energy(d, 0.5), torch.tensor([0.0 + 0.01 + 0.5 * (0.02 + 0.03)]))


def test_thumb_energy_distance_and_facing():
    pulp = torch.tensor([[[0.0, 0.0, 0.01], [0.0, 0.0, 0.01]]])
    normals = torch.tensor([[[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]])
    dist, facing = E.thumb_energy(pulp, normals, torch.zeros(1, 3), torch.tensor([[0.0, 0.0, 1.0]]))
    assert torch.allclose(dist, torch.tensor([0.01]))
    assert facing.item() == pytest.approx(0.0, abs=1e-6)
