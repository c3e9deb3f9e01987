"""The synthesiser's shortcuts give what the plain computations give: the lazy occupancy
and the vertex normals over the faces that matter."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh


def _box():
    return trimesh.creation.box(extents=(0.03, 0.04, 0.05))


def test_lazy_occupancy_has_the_cells_of_a_full_build():
    from regiongrasp_cli.metrics.penetration import ObjectOccupancy

    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.02)
    v, f = mesh.vertices, mesh.faces
    full = ObjectOccupancy.build(v, f)
    lazy = ObjectOccupancy.lazy(v, f)
    nb = lazy.shape // 8
    lazy.ensure(np.zeros(3, np.int64), np.maximum(nb // 2, 1))  # one corner first
    corner = tuple(slice(0, int(n) * 8) for n in np.maximum(nb // 2, 1))
    assert np.array_equal(lazy.any_inside[0][corner], full.any_inside[0][corner])
    assert not lazy.any_inside[0].all()  # not refined elsewhere yet
    lazy.complete()
    for a, b in zip(lazy.any_inside + lazy.all_inside, full.any_inside + full.all_inside):
        assert np.array_equal(a, b)


def test_volume_with_a_lazy_occupancy_matches_the_naive_count():
    from regiongrasp_cli.metrics.penetration import (ObjectOccupancy, interpenetration_volume,
                                                     interpenetration_volume_naive)

    obj = _box()
    hand = trimesh.creation.icosphere(subdivisions=2, radius=0.012)
    hand.apply_translation((0.015, 0.0, 0.01))
    occ = ObjectOccupancy.lazy(obj.vertices, obj.faces)
    iv = interpenetration_volume(hand.vertices, hand.faces, obj.vertices, obj.faces, occupancy=occ)
    assert iv == pytest.approx(interpenetration_volume_naive(hand.vertices, hand.faces, obj.vertices, obj.faces))
    assert iv > 0


def test_normals_over_the_touching_faces_are_the_same_bits():
    from regiongrasp_cli.hand import load_hand
    from regiongrasp_cli.synth.energies import faces_touching, vertex_normals
    from regiongrasp_cli.synth.hand import SynthHand

    hand = SynthHand.from_asset(load_hand("open"))
    ids = torch.cat([hand.sets.thumb_pulp, hand.sets.sub])
    gen = torch.Generator().manual_seed(0)
    base = hand.model(global_orient=torch.randn(3, 3, generator=gen),
                      hand_pose=0.3 * torch.randn(3, 45, generator=gen)).vertices.detach()
    grads = torch.randn(3, len(ids), 3, generator=gen)
    out = []
    for faces in (hand.faces, faces_touching(hand.faces, ids)):
        v = base.clone().requires_grad_(True)
        n = vertex_normals(v, faces)[:, ids]
        (n * grads).sum().backward()
        out.append((n.detach(), v.grad))
    assert torch.equal(out[0][0], out[1][0]) and torch.equal(out[0][1], out[1][1])
