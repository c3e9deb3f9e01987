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
    from regiongrasp_cli.fitting.energies import faces_touching
    from regiongrasp_cli.geometry.normals import vertex_normals_torch
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.hand import load_hand

    hand = FitHand.from_asset(load_hand("open"))
    ids = torch.cat([hand.sets.thumb_pulp, hand.sets.sub])
    gen = torch.Generator().manual_seed(0)
    base = hand.model(global_orient=torch.randn(3, 3, generator=gen),
                      hand_pose=0.3 * torch.randn(3, 45, generator=gen)).vertices.detach()
    grads = torch.randn(3, len(ids), 3, generator=gen)
    out = []
    for faces in (hand.faces, faces_touching(hand.faces, ids)):
        v = base.clone().requires_grad_(True)
        n = vertex_normals_torch(v, faces)[:, ids]
        (n * grads).sum().backward()
        out.append((n.detach(), v.grad))
    assert torch.equal(out[0][0], out[1][0]) and torch.equal(out[0][1], out[1][1])


def test_optimise_chunks_split_only_into_parts_of_at_least_the_chunk():
    from regiongrasp_cli.synth.synthesise import optimise_chunks

    assert optimise_chunks(32, 16) == [(0, 16), (16, 32)]
    assert optimise_chunks(40, 20) == [(0, 20), (20, 40)]
    assert optimise_chunks(32, 20) == [(0, 32)]
    assert optimise_chunks(32, 8) == [(0, 32)]
    assert optimise_chunks(8, 4) == [(0, 8)]


def test_chunked_optimisation_gives_the_whole_batch_result(monkeypatch):
    """Same candidates, values and accepted set as optimising each batch as one."""
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.fitting.optimise import OptimConfig
    from regiongrasp_cli.fitting.scene import Scene
    from regiongrasp_cli.hand import load_hand
    from regiongrasp_cli.synth import synthesise as run

    hand = FitHand.from_asset(load_hand("open"))
    mesh = _box()
    scene = Scene.build("box", mesh)
    cfg = run.SynthConfig(grasps_per_object=8, batch_size=32, targets_per_object=8, max_candidates_factor=4,
                          simulate=False, optim=OptimConfig(steps=8))
    used = []
    split = run.optimise_chunks
    monkeypatch.setattr(run, "optimise_chunks", lambda bsz, first: used.append(split(bsz, first)) or used[-1])
    chunked = run.synthesise_object(scene, hand, [mesh], cfg)
    assert any(len(parts) == 2 for parts in used)  # the case under test happened
    monkeypatch.setattr(run, "optimise_chunks", lambda bsz, first: [(0, bsz)])
    whole = run.synthesise_object(scene, hand, [mesh], cfg)
    assert set(chunked.accepted) == set(whole.accepted)
    def same(a, b):
        return np.array_equal(a, b, equal_nan=a.dtype.kind == "f")

    for k in whole.accepted:
        assert same(chunked.accepted[k], whole.accepted[k]), k
    for k in whole.candidates:
        assert same(chunked.candidates[k], whole.candidates[k]), k
    assert len(whole.candidates["failed"]) >= 1
