"""The screen's last resort: hands sunk deeper than the screen allows are moved out along
the cloud's normals, by translation alone (the others left as decoded), and screened again."""

from pathlib import Path

import numpy as np
import pytest
import torch

from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate
from regiongrasp_cli.grasps.pushout import cloud_query, push_out, pushed_out
from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.grasps.screen import MAX_DEPTH_M, PUSH_OUT_M
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import select_region

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BOTTLE, BOTTLE_CENTRE = EXAMPLES / "bottle.obj", (0.034, 0.0, 0.08)
RADIUS = 0.04


def _sphere_cloud(n: int = 4000):
    g = np.random.default_rng(0).normal(size=(n, 3))
    normals = g / np.linalg.norm(g, axis=1, keepdims=True)
    return RADIUS * normals, normals


def test_cloud_push_out_moves_only_deep_points_to_the_surface():
    points, normals = _sphere_cloud()
    blob = torch.randn(2, 30, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64) * 0.003
    blob[0] += torch.tensor([RADIUS - 0.025, 0.0, 0.0], dtype=torch.float64)  # 2.5 cm deep
    blob[1] += torch.tensor([0.0, RADIUS + 0.02, 0.0], dtype=torch.float64)  # 2 cm outside
    t = push_out(blob, cloud_query(points, normals), tolerance=0.002, iterations=8)
    assert torch.equal(t[1], torch.zeros(3, dtype=torch.float64))
    moved = (blob[0] + t[0]).norm(dim=-1)
    assert moved.min() >= RADIUS - 0.003  # no point deeper than the tolerance (+ the cloud's facets)
    assert moved.min() <= RADIUS + 0.002  # and not pushed beyond the surface
    assert t[0, 0] > 0.015 and t[0, 1:].abs().max() < 0.005  # outwards, along +x


@pytest.fixture(scope="module")
def bottle_hands():
    sampler = GraspSampler.load(device="cpu")
    m = sampler.config
    obj = prepare_object(BOTTLE, num_points=m.num_points, seed=0, num_patches=m.o_enc.num_patches,
                         patch_size=m.o_enc.patch_size)
    region = select_region(obj, center=BOTTLE_CENTRE)
    return sampler, obj, region, sampler.sample(obj, region, 64, seed=0)


def _depth(sampler, obj, vertices):
    query = cloud_query(obj.points_model, obj.sample.normals)
    probe = torch.as_tensor(vertices[:, sampler.hand_point_idx], dtype=torch.float64)
    return (-query(probe)[0]).amax(1).numpy()


def test_only_hands_the_screen_would_refuse_are_moved(bottle_hands):
    sampler, obj, _, hands = bottle_hands
    before = _depth(sampler, obj, hands.vertices)
    deep = before > MAX_DEPTH_M
    assert deep.any() and (~deep).any(), before  # the bottle's draws have both kinds
    out = pushed_out(hands, obj, sampler.hand_point_idx)
    shift = out.transl - hands.transl
    assert np.array_equal(out.transl[~deep], hands.transl[~deep])
    assert np.array_equal(out.vertices[~deep], hands.vertices[~deep])
    assert (np.linalg.norm(shift[deep], axis=1) > 0).mean() >= 0.8
    np.testing.assert_allclose(out.vertices - hands.vertices, np.broadcast_to(shift[:, None], hands.vertices.shape),
                               atol=1e-6)  # translation only
    assert np.array_equal(out.rotmats, hands.rotmats)
    after = _depth(sampler, obj, out.vertices)
    # most end at the tolerance; a hand closed round the bottle tighter than the bottle is
    # wide cannot get out by translation (its far side sinks as its near side leaves)
    assert np.median(after[deep]) <= PUSH_OUT_M + 5e-4, after[deep]
    assert (after[deep] <= before[deep]).all()  # a push that would not help is not made
    assert pushed_out(hands, obj, sampler.hand_point_idx, tolerance=0.0) is hands


def test_generated_parameters_pose_the_pushed_hands(bottle_hands):
    sampler = bottle_hands[0]
    grasps = generate([BOTTLE], [RegionRequest(center=BOTTLE_CENTRE)], sampler, GenerateOptions(num_grasps=6, seed=0))[0][2]
    screen = grasps.meta["screen"]
    assert screen["kept_passing"] == 6 and screen["pushed_out"]["kept"], screen  # pushed copies fill up
    assert max(screen["sample_index"]) < screen["drawn"]  # each named by the draw it was pushed from
    t = lambda x: torch.as_tensor(x)  # noqa: E731
    out = sampler.hand_model(global_orient=t(grasps.global_orient), hand_pose=t(grasps.hand_pose),
                             betas=t(grasps.betas), transl=t(grasps.transl))
    np.testing.assert_allclose(out.vertices.numpy(), grasps.vertices, atol=2e-5)
