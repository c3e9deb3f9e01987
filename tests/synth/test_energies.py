"""Energy terms on known geometry (sphere, box); the SDF grid they query is tested in tests/objects."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.fitting import energies as E
from regiongrasp_cli.geometry.normals import vertex_normals_torch

from tests.geometry.reference import vertex_normals_reference


@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=4, radius=0.04)


def test_vertex_normals_point_outward_on_sphere(sphere):
    v = torch.tensor(sphere.vertices, dtype=torch.float32)[None]
    n = vertex_normals_torch(v, torch.tensor(sphere.faces))
    cos = (n[0] * torch.nn.functional.normalize(v[0], dim=-1)).sum(-1)
    assert cos.min() > 0.99


def test_vertex_normals_match_the_reference_values_and_gradients():
    from regiongrasp_cli.hand import HandModel, load_hand

    model = HandModel(load_hand("open"))
    g = torch.Generator().manual_seed(0)
    with torch.no_grad():
        v0 = model(hand_pose=0.3 * torch.randn(3, 45, generator=g)).vertices.double()
    w = torch.randn(v0.shape, generator=g, dtype=torch.float64)
    grads = []
    for fn in (vertex_normals_torch, vertex_normals_reference):
        v = v0.clone().requires_grad_(True)
        out = fn(v, model.faces)
        (out * w).sum().backward()
        grads.append((out.detach(), v.grad))
    assert torch.allclose(grads[0][0], grads[1][0], atol=1e-12)
    assert torch.allclose(grads[0][1], grads[1][1], atol=1e-9)


def test_object_penetration_nearest_vertex_as_cdist():
    g = torch.Generator().manual_seed(1)
    pts = 0.05 * torch.randn(2, 200, 3, generator=g, dtype=torch.float64)
    hv = 0.05 * torch.randn(2, 300, 3, generator=g, dtype=torch.float64)
    hn = torch.nn.functional.normalize(torch.randn(2, 300, 3, generator=g, dtype=torch.float64), dim=-1)
    dmin, idx = torch.cdist(pts, hv).min(dim=2)
    v, n = (torch.gather(x, 1, idx[..., None].expand(-1, -1, 3)) for x in (hv, hn))
    expected = ((-((pts - v) * n).sum(-1)).clamp(min=0.0) * (dmin < 0.02)).sum(1)
    assert torch.allclose(E.object_penetration(pts, hv, hn, radius=0.02), expected, atol=1e-12)


def test_hand_penetration_counts_only_inside():
    sd = torch.tensor([[0.01, -0.002, -0.003, 0.0]])
    assert torch.allclose(E.hand_penetration(sd), torch.tensor([0.005]))


def test_object_penetration_box_hand():
    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    hv = torch.tensor(trimesh.remesh.subdivide_to_size(box.vertices, box.faces, 0.005)[0], dtype=torch.float32)
    hf = torch.tensor(trimesh.remesh.subdivide_to_size(box.vertices, box.faces, 0.005)[1])
    hn = vertex_normals_torch(hv[None], hf)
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
