"""Grip test on known geometry: a two-finger gripper on a box (same articulated machinery as
the hand), one finger alone, determinism, and the real open hand closed around a cylinder."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.physics.closure import hand_epsilon
from regiongrasp_cli.physics.grip import GripSettings, GripTester, Rig, hand_rig
from regiongrasp_cli.physics.simulate import ObjectShape

HALF = 0.02  # a 4 cm cube at the origin (32 g at 500 kg/m^3)


def _block(lo, hi, n: int = 3) -> np.ndarray:
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def _gripper(sides=(-1, 1), gap: float = 0.0005, squeeze: float = 0.15) -> Rig:
    """A fixed base block 4.5-6 cm above the cube (+y) and, per side s, a finger hinged at
    (s 4.1 cm, 4.2 cm, 0) about -s z: a knuckle there and an 8 mm pad (3 x 3 cm) facing the
    cube's s-x face `gap` away, one convex part; closing turns the pad towards the cube."""
    parts = [_block((-0.06, 0.045, -0.015), (0.06, 0.06, 0.015))]
    pivots, axes = [np.array([0.0, 0.05, 0.0])], [np.zeros(3)]
    for s in sides:
        face = s * (HALF + gap)
        outer = face + s * 0.008
        pad = _block((min(face, outer), -0.015, -0.015), (max(face, outer), 0.015, 0.015))
        knuckle = _block((min(s * 0.045, s * 0.037), 0.04, -0.005), (max(s * 0.045, s * 0.037), 0.044, 0.005))
        parts.append(np.concatenate([pad, knuckle]))
        pivots.append(np.array([s * 0.041, 0.042, 0.0]))
        axes.append(np.array([0.0, 0.0, -float(s)]))
    n = len(parts)
    return Rig(tuple(parts), (-1,) + (0,) * (n - 1), np.array(pivots), np.array(axes),
               np.r_[0.0, np.full(n - 1, squeeze)])


@pytest.fixture(scope="module")
def cube():
    mesh = trimesh.creation.box(extents=(2 * HALF,) * 3)
    return mesh, ObjectShape.from_parts([mesh])


@pytest.fixture(scope="module")
def tester():
    t = GripTester()
    yield t
    t.close()


def test_two_fingers_hold_the_box_in_all_six_directions(cube, tester):
    mesh, shape = cube
    rig = _gripper()
    assert hand_epsilon(np.concatenate(rig.parts[1:]), mesh) > 1e-3
    res = tester.test(rig, "cube", shape, mesh.volume)
    assert res.success, res.displacement_cm
    assert set(res.displacement_cm) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    assert max(res.displacement_cm.values()) < 2.0


def test_one_finger_on_one_face_fails(cube, tester):
    mesh, shape = cube
    rig = _gripper(sides=(-1,))
    assert hand_epsilon(np.concatenate(rig.parts[1:]), mesh) == 0.0
    res = tester.test(rig, "cube", shape, mesh.volume)
    assert not res.success
    assert not res.held["+x"]  # pushed away from the only pad, nothing stops it


def test_same_inputs_give_identical_displacements(cube, tester):
    mesh, shape = cube
    a = tester.test(_gripper(), "cube", shape, mesh.volume)
    tester.test(_gripper(sides=(1,)), "cube", shape, mesh.volume)  # something else in between
    b = GripTester().test(_gripper(), "cube", shape, mesh.volume)
    c = tester.test(_gripper(), "cube", shape, mesh.volume)
    assert a.displacement_cm == b.displacement_cm == c.displacement_cm


def test_effective_friction_is_the_product():
    s = GripSettings()
    assert s.effective_friction == pytest.approx(s.hand_friction * s.object_friction)
    assert 0.4 <= s.effective_friction <= 1.0


def _close_hand_on_cylinder(model, centre: np.ndarray, radius: float, half_length: float,
                            step: float = 0.02, max_angle: float = 1.6):
    """GraspIt-style auto-grasp of the open hand around a cylinder along z: every finger's
    joints flex together by `step`; once a segment touches (a vertex within 1 mm of the
    surface), that joint and the ones proximal to it stop. Returns the posed HandOutput."""
    from regiongrasp_cli.hand.derive import dominant_joint
    from regiongrasp_cli.hand.limits import pose_from_angles
    from regiongrasp_cli.hand.skeleton import FINGER_JOINTS

    seg = dominant_joint(model.weights.numpy())
    angles = torch.zeros(1, 15, 3, dtype=torch.float64)
    moving = {j for chain in FINGER_JOINTS.values() for j in chain}
    axes = model.joint_axes.double()

    def pose():
        with torch.no_grad():
            return model(hand_pose=pose_from_angles(angles, axes).float())

    while moving:
        for j in moving:
            angles[0, j - 1, 0] += step
        v = pose().vertices[0].numpy().astype(np.float64)
        radial = np.linalg.norm(v[:, :2] - centre[:2], axis=1) - radius
        touching = (radial < 0.001) & (np.abs(v[:, 2] - centre[2]) < half_length)
        for chain in FINGER_JOINTS.values():
            for k, j in enumerate(chain):
                if touching[seg == j].any() or angles[0, j - 1, 0] >= max_angle:
                    moving -= set(chain[: k + 1])
    return pose()


def test_open_hand_closed_around_a_cylinder_holds(tester):
    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.hand.derive import dominant_joint

    model = HandModel(load_hand("open"))
    with torch.no_grad():
        flat = model()
    v0, j0 = flat.vertices[0].numpy(), flat.joints[0].numpy()
    radius, half_length = 0.02, 0.045
    mcp_x = j0[[1, 4, 7, 10], 0].mean()
    palm = v0[dominant_joint(model.weights.numpy()) == 0]
    near = palm[np.abs(palm[:, 0] - (mcp_x - 0.005)) < 0.01]
    centre = np.array([mcp_x - 0.005, near[:, 1].max() + radius + 0.001, j0[[1, 4, 7, 10], 2].mean()])
    out = _close_hand_on_cylinder(model, centre, radius, half_length)
    cyl = trimesh.creation.cylinder(radius=radius, height=2 * half_length, sections=48)
    cyl.apply_translation(centre)
    verts = out.vertices[0].numpy().astype(np.float64)
    assert hand_epsilon(verts, cyl) > 1e-3
    rig = hand_rig(verts, model.weights.numpy(), out.transforms[0].numpy(), model.joint_axes.numpy(), model.parents)
    res = tester.test(rig, "cylinder", ObjectShape.from_parts([cyl]), cyl.volume)
    assert res.success, res.displacement_cm
