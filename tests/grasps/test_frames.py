"""The screen's further rounds in turned frames: the principal frame follows the cloud's
shape, and hands decoded in a turned frame come back onto the object as given."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from regiongrasp_cli.grasps.frames import SCHEDULE, principal_frame, redraw_turn
from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.ops.rotations import random_rotations
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import select_region

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"


def _cloud(seed: int = 0) -> np.ndarray:
    """An egg-like cloud with distinct axes: 12 x 6 x 3 cm, heavier at one end of each."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(3000, 3)) * [0.06, 0.03, 0.015]
    return p + 0.3 * np.abs(p) * np.sign([1.0, 1.0, 1.0])  # skewed: a third moment on every axis


def test_principal_frame_is_a_rotation_that_turns_with_the_cloud():
    points = _cloud()
    frame = principal_frame(points)
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(frame) > 0.999
    np.testing.assert_allclose(np.abs(frame[2]), [1, 0, 0], atol=0.05)  # the longest axis first in size
    for k in range(4):
        rot = random_rotations(1, torch.Generator().manual_seed(k))[0].double().numpy()
        turned = principal_frame(points @ rot.T + [0.3, -0.2, 0.1])  # turned and moved
        np.testing.assert_allclose(turned, frame @ rot.T, atol=1e-6)


def test_the_schedule_turns_long_axis_up_then_down_then_not():
    points = _cloud(1)
    assert SCHEDULE == ("long-up", "long-down", "given")
    long_axis = principal_frame(points)[2]
    up, down, given = (redraw_turn(points, r) for r in (1, 2, 3))
    np.testing.assert_allclose(up @ long_axis, [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(down @ long_axis, [0, 0, -1], atol=1e-9)
    assert given is None and np.allclose(redraw_turn(points, 4), up)
    for r in (up, down):
        assert np.linalg.det(r) > 0.999


def test_hands_decoded_in_a_turned_frame_come_back_onto_the_object(random_weights):
    """sample(turn=R) equals sampling the cloud turned by R (same patches and region) and
    turning those hands back by R^T; its parameters pose its vertices."""
    sampler = GraspSampler.load(random_weights, device="cpu")
    obj = prepare_object(MUG)
    region = select_region(obj, center=(0.0, -0.04, 0.045))
    rot = random_rotations(1, torch.Generator().manual_seed(5))[0].double().numpy()
    offset = obj.frame.offset
    turned = replace(obj, sample=replace(obj.sample, points=(obj.sample.points - offset) @ rot.T + offset,
                                         normals=obj.sample.normals @ rot.T))
    direct = sampler.sample(turned, region, 6, seed=2)
    back = sampler.sample(obj, region, 6, seed=2, turn=rot)
    np.testing.assert_allclose(back.vertices, direct.vertices @ rot.astype(np.float32), atol=2e-5)
    np.testing.assert_allclose(back.rotmats[:, 0], np.swapaxes(rot, 0, 1) @ direct.rotmats[:, 0], atol=1e-5)
    np.testing.assert_allclose(back.rotmats[:, 1:], direct.rotmats[:, 1:], atol=1e-6)  # finger joints as decoded
    nb = sampler.asset.num_betas
    betas = torch.as_tensor(back.betas[:, :nb]) if nb else None
    with torch.no_grad():
        posed = sampler.hand_model(rotmats=torch.as_tensor(back.rotmats), betas=betas,
                                   transl=torch.as_tensor(back.transl)).vertices.numpy()
    np.testing.assert_allclose(posed, back.vertices, atol=2e-5)
