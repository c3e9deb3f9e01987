"""--refine on hands placed deep inside an object: the push-out moves them to the surface, the
energy phase (with its segments term) closes them back onto it, the thumb stays in the
region; and the pieces this relies on (push_out, the segments term, the written-out Adam)."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from regiongrasp_cli.fitting.energies import segment_contact_energy
from regiongrasp_cli.fitting.optimise import Adam
from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
from regiongrasp_cli.grasps.pushout import push_out, sdf_query
from regiongrasp_cli.grasps.refine import RefineConfig, object_scene, refine_grasps
from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.geometry.distance import signed_distance
from regiongrasp_cli.objects.sdf import build_sdf_grid

RADIUS = 0.04
DEEP = 0.02  # how far the placed hands are sunk into the sphere


def _sphere_mesh():
    import trimesh

    return trimesh.creation.icosphere(subdivisions=4, radius=RADIUS)


@pytest.fixture(scope="module")
def deep(tmp_path_factory):
    """Four hands on a 4 cm sphere (region at +x), sunk 2 cm into it.

    The hands are the synthesiser's seeded initial placements (pre-shaped, thumb pulp 1.5 cm
    over region points, palm towards the sphere), not the bundled weights' samples, so the
    case does not move when the weights are retrained; `generate` only supplies the set's
    object, region and hand.
    """
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.synth.init import InitConfig, initial_grasps

    path = tmp_path_factory.mktemp("sphere") / "sphere.obj"
    _sphere_mesh().export(path)
    sampler = GraspSampler.load(device="cpu")
    grasps = generate([path], [RegionRequest(center=(RADIUS, 0.0, 0.0))], sampler,
                      GenerateOptions(num_grasps=4, seed=1))[0][2]
    hand = FitHand.from_asset(sampler.asset)
    obj, ids = grasps.obj, grasps.region.point_ids
    pick = ids[np.linspace(0, len(ids) - 1, len(grasps)).astype(int)]
    f32 = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32)  # noqa: E731
    target, normal = f32(obj.points_model[pick]), f32(obj.sample.normals[pick])
    init = initial_grasps(hand, object_scene(grasps).sdf, torch.zeros(3), target, normal,
                          torch.arange(len(grasps)) % len(hand.grasp_types), torch.Generator().manual_seed(0),
                          InitConfig())
    shift = -(DEEP + InitConfig().gap) * normal  # (K, 3) along each target's inward normal
    with torch.no_grad():
        out = hand.model(global_orient=init.global_orient, hand_pose=init.hand_pose, transl=init.transl + shift)
    f = lambda x: x.numpy().astype(np.float32)  # noqa: E731
    placed = replace(grasps, global_orient=f(init.global_orient), hand_pose=f(init.hand_pose),
                     betas=np.zeros_like(grasps.betas),
                     transl=f(init.transl), vertices=f(out.vertices) - f(shift)[:, None])
    sunk = replace(placed, transl=f(init.transl + shift), vertices=f(out.vertices))
    return sampler, sunk, hand, _thumb_in_region(placed)


def _thumb_in_region(grasps) -> np.ndarray:
    """(K, n) whether each thumb-pulp vertex's nearest resampled point is a region point."""
    pulp = grasps.vertex_sets["thumb_pulp"]
    pts = grasps.obj.points_model
    nearest = np.linalg.norm(grasps.vertices[:, pulp][:, :, None] - pts[None, None], axis=-1).argmin(2)
    return np.isin(nearest, grasps.region.point_ids)


@pytest.fixture(scope="module")
def refined_deep(deep):
    _, sunk, hand, _ = deep
    return refine_grasps(sunk, hand, RefineConfig(steps=30))


def _mesh_sd(grasps) -> np.ndarray:
    """(K, V) signed distance of every hand vertex to the object mesh (model frame)."""
    obj = grasps.obj
    v = grasps.vertices.astype(np.float64).reshape(-1, 3)
    return signed_distance(v, obj.mesh.vertices_m - obj.frame.offset, obj.mesh.faces).reshape(len(grasps), -1)


def test_deep_hands_end_touching_not_inside(deep, refined_deep):
    _, sunk, _, _ = deep
    before = _mesh_sd(sunk)
    assert (before.min(1) < -0.01).all()  # the start really is deep
    refined, info = refined_deep
    assert (info.push_m > 0).all() and not info.kept_sampled.any()
    sd = _mesh_sd(refined)
    depth = np.clip(-sd.min(1), 0, None)
    assert depth.max() < 0.006, depth  # not inside (placed: > 2 cm)
    touching = (sd <= 0.005).sum(1)  # vertices in contact, the metrics' 5 mm
    # not pushed away: each hand still touches with a patch, not a point. Measured on these
    # four pre-shaped hands: 125, 111, 89, 69 vertices; the refinement before the push-out and
    # segments term left 12-32 on sampled hands (v1 weights).
    assert np.median(touching) >= 60 and (touching >= 40).all(), touching
    assert (info.energy_after <= info.energy_before + 1e-4).all()


def test_deep_hands_keep_the_thumb_in_the_region(deep, refined_deep):
    sampled_in = deep[3].mean(1) >= 0.5  # (K,) the placed thumb was on the region (CR >= 0.5)
    assert sampled_in.sum() >= 2  # the case tests something
    refined, _ = refined_deep
    sd = _mesh_sd(refined)[:, refined.vertex_sets["thumb_pulp"]]
    in_region = _thumb_in_region(refined)
    # strict region contact (the metrics' definition: a pulp vertex within 5 mm, in the region)
    # for every hand whose placed thumb was on the region (CR >= 0.5 before sinking; three of
    # the four here, the fourth's pulp straddles the region's edge). Measured: all four end in
    # strict contact, pulp-in-region fractions 1.0, 0.38, 0.90, 0.52 (the push-out of a hand
    # 2 cm deep in a 4 cm sphere slides the thumb along the surface).
    assert ((sd <= 0.005) & in_region).any(1)[sampled_in].all()


def test_push_out_moves_only_deep_points_to_the_surface():
    grid = build_sdf_grid(_sphere_mesh()).with_gradient()
    # Hand 0: a blob 2.5 cm deep on the +x side; hand 1: already outside (1 cm off).
    blob = torch.randn(2, 30, 3, generator=torch.Generator().manual_seed(0)) * 0.003
    blob[0] += torch.tensor([RADIUS - 0.025, 0.0, 0.0])
    blob[1] += torch.tensor([0.0, RADIUS + 0.02, 0.0])
    t = push_out(blob, sdf_query(grid), tolerance=0.002, iterations=8)
    assert torch.allclose(t[1], torch.zeros(3))
    moved = (blob[0] + t[0]).norm(dim=-1)  # distance from the sphere centre
    assert moved.min() >= RADIUS - 0.0025  # no point deeper than the tolerance (+ grid error)
    assert moved.min() <= RADIUS + 0.002  # and not pushed beyond the surface
    assert t[0, 0] > 0.015 and t[0, 1:].abs().max() < 0.005  # outwards, along +x


def test_segment_term_pulls_near_segments_only():
    mask = torch.ones(3, 2, dtype=torch.bool)
    mask[2, 1] = False
    sd = torch.tensor([[[-0.004, 0.01], [0.006, 0.008], [0.5, -1.0]]], requires_grad=True)  # (1, 3, 2)
    e = segment_contact_energy(sd, mask, temperature=1e-4, reach=0.02)
    # segment 0 touches (inside counts 0), segment 1 is 6 mm off, segment 2 beyond reach
    # (its padded -1.0 is masked out): 0 + 0.006 + 0.02
    assert float(e.detach()) == pytest.approx(0.026, abs=1e-4)
    e.sum().backward()
    g = sd.grad[0]
    assert g[1, 0] > 0.9 and g[0].abs().max() < 1e-6 and g[2].abs().max() == 0


def test_written_out_adam_matches_torch():
    torch.manual_seed(0)
    a = torch.randn(5, 3, requires_grad=True)
    b = a.detach().clone().requires_grad_(True)
    mine, ref = Adam([(a, 0.1)]), torch.optim.Adam([b], lr=0.1)
    for i in range(30):
        for p, opt in ((a, mine), (b, ref)):
            opt.zero_grad()
            ((p**4).sum() + p.sin().prod()).backward()
            opt.step()
        mine.lrs = [0.1 * (1 - i / 40)]
        ref.param_groups[0]["lr"] = mine.lrs[0]
    torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def test_zero_steps_do_not_push(deep):
    _, sunk, hand, _ = deep
    refined, info = refine_grasps(sunk, hand, RefineConfig(steps=0), scene=object_scene(sunk))
    np.testing.assert_allclose(refined.vertices, sunk.vertices, atol=2e-5)
    assert (info.push_m == 0).all()
