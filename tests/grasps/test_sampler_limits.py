"""Decoded hands keep every finger joint within the hand's anatomical limits."""

from pathlib import Path

import numpy as np
import torch

from regiongrasp_cli.grasps.sampler import GraspSampler
from regiongrasp_cli.hand.limits import joint_angles, joint_limit_violation
from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from regiongrasp_cli.points.prepare import prepare_object
from regiongrasp_cli.points.region import select_region

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"


def _limits(sampler):
    return (torch.as_tensor(np.asarray(sampler.asset.joint_axes), dtype=torch.float32),
            torch.as_tensor(np.asarray(sampler.asset.joint_limits), dtype=torch.float32))


def test_random_weights_decode_hands_within_the_limits(random_weights):
    """Random weights decode poses far outside the limits; what comes out is inside them and
    the hand's vertices are the projected pose's."""
    sampler = GraspSampler.load(random_weights, device="cpu")
    obj = prepare_object(MUG)
    region = select_region(obj, center=(0.0, -0.04, 0.045))
    hands = sampler.sample(obj, region, num_grasps=6, seed=0)
    axes, limits = _limits(sampler)
    pose = matrix_to_axis_angle(torch.as_tensor(hands.rotmats[:, 1:])).reshape(6, 45)
    assert joint_limit_violation(pose, axes, limits).max() < 1e-5
    out = sampler.hand_model(rotmats=torch.as_tensor(hands.rotmats), betas=torch.as_tensor(hands.betas),
                             transl=torch.as_tensor(hands.transl))
    np.testing.assert_allclose(out.vertices.numpy(), hands.vertices, atol=1e-6)


def test_hands_within_the_limits_are_left_bit_for_bit(random_weights):
    sampler = GraspSampler.load(random_weights, device="cpu")
    axes, limits = _limits(sampler)
    mid = limits.mean(-1)  # (15, 3): every angle in the middle of its range
    inside = torch.einsum("jk,jkc->jc", mid, axes).reshape(1, 45)
    outside = inside.clone()
    outside[0, :3] = outside[0, :3] + 1.5 * axes[0, 0]  # the index MCP flexed to 116 degrees (limit 90)
    rot = torch.eye(3).expand(2, 16, 3, 3).clone()
    rot[:, 1:] = axis_angle_to_matrix(torch.cat([inside, outside]).reshape(2, 15, 3))
    fixed = sampler._within_limits(rot)
    assert torch.equal(fixed[0], rot[0]) and not torch.equal(fixed[1], rot[1])
    ang = joint_angles(matrix_to_axis_angle(fixed[1:, 1:]).reshape(1, 45), axes)
    assert abs(float(ang[0, 0, 0]) - float(limits[0, 0, 1])) < 1e-4  # clamped at the upper flexion limit
