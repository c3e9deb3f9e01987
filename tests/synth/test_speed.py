"""The synthesiser's shortcuts give what the plain computations give: the vertex normals
over the faces that matter, and hands optimised in chunks of a batch."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh


def _box():
    return trimesh.creation.box(extents=(0.03, 0.04, 0.05))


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
