"""pybullet displacement test: a clamped box stays, an unheld one falls as free fall predicts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from tests.metrics.shapes import box

from regiongrasp_cli.physics import SimSettings, free_fall_distance, get_simulator


def clamp(overlap: float = 0.001) -> trimesh.Trimesh:
    """Two static 1 cm slabs pressing on the +-x faces of a 4 cm cube by `overlap` metres."""
    left = box((0.01, 0.08, 0.08), (-0.025 + overlap, 0.0, 0.0))
    right = box((0.01, 0.08, 0.08), (0.025 - overlap, 0.0, 0.0))
    return trimesh.util.concatenate([left, right])


@pytest.fixture(scope="module")
def cube():
    return [box((0.04, 0.04, 0.04))]


def test_free_fall_formula():
    # 9.8 m/s^2 * (1/240 s)^2 * 35 * 36 / 2 = 10.72 cm (semi-implicit Euler, no damping)
    assert free_fall_distance() == pytest.approx(9.8 / 240**2 * 630 * 100)
    assert free_fall_distance() == pytest.approx(10.72, abs=0.01)


def test_clamped_box_stays_put(cube):
    sim = get_simulator()
    hand = clamp()
    result = sim.displacement(hand.vertices, hand.faces, "cube", cube)
    assert not result.failed
    assert result.displacement_cm < 0.5
    strict = sim.strict_displacement(hand.vertices, hand.faces, "cube", cube)
    assert not strict.failed and strict.stable
    assert set(strict.per_direction_cm) == {"+x", "-x", "+y", "-y", "+z", "-z"}


def test_far_hand_lets_the_box_fall(cube):
    sim = get_simulator()
    far = box((0.01, 0.08, 0.08), (0.5, 0.0, 0.0))
    result = sim.displacement(far.vertices, far.faces, "cube", cube)
    # pybullet's default linear damping (0.04) takes off about 0.3 %.
    assert result.displacement_cm == pytest.approx(free_fall_distance(), rel=0.01)
    strict = sim.strict_displacement(far.vertices, far.faces, "cube", cube)
    assert not strict.stable
    assert strict.max_displacement_cm >= SimSettings().strict_stop_cm


def test_compound_parts_fall_together_from_their_centre_of_mass():
    sim = get_simulator()
    parts = [box((0.04, 0.04, 0.04)), box((0.02, 0.02, 0.02), (0.03, 0.0, 0.0))]
    far = box((0.01, 0.08, 0.08), (0.5, 0.0, 0.0))
    result = sim.displacement(far.vertices, far.faces, "two-boxes", parts)
    assert result.displacement_cm == pytest.approx(free_fall_distance(), rel=0.01)


def test_non_finite_hand_is_a_failed_simulation(cube):
    sim = get_simulator()
    hand = clamp()
    verts = hand.vertices.copy()
    verts[0] = np.nan
    result = sim.displacement(verts, hand.faces, "cube", cube)
    assert result.failed and result.displacement_cm == SimSettings().fail_displacement_cm


def test_many_grasps_survive_world_resets(cube):
    sim = get_simulator()
    hand = clamp()
    old = sim.reset_every
    sim.reset_every = 3
    try:
        values = [sim.displacement(hand.vertices, hand.faces, "cube", cube).displacement_cm for _ in range(7)]
    finally:
        sim.reset_every = old
    assert max(values) < 0.5
    assert sim.p.getNumBodies(physicsClientId=sim.client) == 0


def test_capped_hull_keeps_the_extremes():
    from regiongrasp_cli.objects.convex import cap_hull

    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    hull = cap_hull(ball.vertices, 64)
    assert len(hull.vertices) <= 64 and hull.is_watertight
    assert hull.volume == pytest.approx(ball.volume, rel=0.15)


def test_each_grasp_simulates_the_same_in_a_fresh_world(cube):
    """One client serves every grasp of a process (bodies added, stepped, removed); a grasp's
    GD must not depend on what ran before it: a fresh client per grasp gives the same bits
    (measured on the mug's 20 generated grasps too, README "Speed")."""
    from regiongrasp_cli.physics.simulate import Simulator

    tilted = clamp(0.0004)
    tilted = tilted.copy()
    tilted.apply_transform(trimesh.transformations.rotation_matrix(0.3, (0, 1, 0)))
    hands = [clamp(0.001), tilted, box((0.01, 0.08, 0.08), (0.5, 0.0, 0.0)), clamp(0.0002)]
    shared = get_simulator()
    first = [shared.displacement(h.vertices, h.faces, "cube", cube).displacement_cm for h in hands]
    again = [shared.displacement(h.vertices, h.faces, "cube", cube).displacement_cm for h in reversed(hands)][::-1]
    fresh = []
    for h in hands:
        sim = Simulator()
        fresh.append(sim.displacement(h.vertices, h.faces, "cube", cube).displacement_cm)
        sim.close()
    assert first == again == fresh
    assert len(set(first)) == len(first)  # four different outcomes, not one value four times
