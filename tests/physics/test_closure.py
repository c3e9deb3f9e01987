"""Ferrari-Canny epsilon on known geometry: opposed pads, one face, two points."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from regiongrasp_cli.physics.closure import (
    contact_wrenches,
    find_contacts,
    force_closure,
    friction_pyramid,
    grasp_epsilon,
    hand_epsilon,
    object_frame,
    wrench_epsilon,
)

HALF = 0.02  # a 4 cm cube at the origin


def _cube() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(2 * HALF,) * 3)


def _pad(x: float, n: int = 5, half: float = 0.012) -> np.ndarray:
    """n x n points on the plane x = x, a square pad of side 2 * half."""
    g = np.linspace(-half, half, n)
    yy, zz = np.meshgrid(g, g)
    return np.column_stack([np.full(yy.size, x), yy.ravel(), zz.ravel()])


def test_pyramid_edges_have_unit_normal_component():
    n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    f = friction_pyramid(n, mu=0.5, sides=8)
    assert f.shape == (2, 8, 3)
    assert np.allclose(np.einsum("nkc,nc->nk", f, n), 1.0)
    tang = f - n[:, None]
    assert np.allclose(np.linalg.norm(tang, axis=-1), 0.5)


def test_opposed_pads_are_in_force_closure():
    cube = _cube()
    centre, radius = object_frame(cube)
    hand = np.concatenate([_pad(HALF + 0.001), _pad(-HALF - 0.001)])
    con = find_contacts(hand, cube)
    assert len(con.points) == len(hand)
    assert np.allclose(np.abs(con.points[:, 0]), HALF)
    assert np.allclose(con.normals, -np.sign(con.points[:, :1]) * np.array([1.0, 0.0, 0.0]))
    eps = grasp_epsilon(con.points, con.normals, centre, radius)
    assert eps > 0.01 and force_closure(eps)
    assert hand_epsilon(hand, cube) == eps


def test_pads_on_one_face_are_not():
    cube = _cube()
    eps = hand_epsilon(np.concatenate([_pad(HALF + 0.001), _pad(HALF + 0.0005, 3, 0.018)]), cube)
    assert eps == 0.0 and not force_closure(eps)


def test_two_point_contacts_are_about_zero():
    points = np.array([[HALF, 0.0, 0.0], [-HALF, 0.0, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    eps = grasp_epsilon(points, normals, np.zeros(3), np.sqrt(3) * HALF)
    assert eps < 1e-3 and not force_closure(eps)


def test_far_vertices_are_no_contacts_and_the_cap_holds():
    cube = _cube()
    assert len(find_contacts(_pad(HALF + 0.004), cube).points) == 0  # 4 mm away: beyond 3 mm
    many = np.concatenate([_pad(HALF + 0.001, 9), _pad(-HALF + 0.001, 9)])  # 162, half inside
    con = find_contacts(many, cube, max_contacts=64)
    assert len(con.points) == 64 and len(set(con.vertex_ids.tolist())) == 64
    again = find_contacts(many, cube, max_contacts=64)
    assert np.array_equal(con.vertex_ids, again.vertex_ids)


def test_expanding_polytope_matches_the_whole_hull():
    rng = np.random.default_rng(3)
    for trial in range(4):
        p = rng.normal(size=(8, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        if trial == 3:
            p[:, 2] = np.abs(p[:, 2])  # one hemisphere only: may not close
        w = contact_wrenches(0.03 * p, -p, np.zeros(3), 0.03)
        off = ConvexHull(w).equations[:, -1].max()
        want = -off if off < 0 else 0.0
        assert abs(wrench_epsilon(w) - want) < 1e-9


def test_degenerate_sets_give_zero():
    assert wrench_epsilon(np.zeros((10, 6))) == 0.0
    assert wrench_epsilon(np.ones((3, 6))) == 0.0
    flat = np.random.default_rng(0).normal(size=(40, 6))
    flat[:, 5] = 0.0  # rank 5
    assert wrench_epsilon(flat) == 0.0
    assert grasp_epsilon(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(3), 1.0) == 0.0


def _random_grasp_wrenches(rng, contacts: int) -> np.ndarray:
    """Wrenches of `contacts` contacts on a unit-radius sphere patch set, some on a cap only."""
    p = rng.normal(size=(contacts, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    if rng.random() < 0.3:
        p[:, 2] = np.abs(p[:, 2]) + 0.3  # a cap: often not in closure
        p /= np.linalg.norm(p, axis=1, keepdims=True)
    return contact_wrenches(0.04 * p, -p, np.zeros(3), 0.04)


def test_expanding_polytope_matches_the_whole_hull_on_pyramids_of_many_contacts():
    rng = np.random.default_rng(11)
    for _ in range(6):
        w = _random_grasp_wrenches(rng, 12)
        off = ConvexHull(w).equations[:, -1].max()
        assert abs(wrench_epsilon(w) - (-off if off < 0 else 0.0)) < 1e-12


def test_enough_stops_early_with_a_lower_bound_and_the_same_verdict():
    """`enough` (the screen's pass/fail use): the value returned is at most the exact epsilon,
    above `enough` exactly when the exact one is; a set that does not close still gives 0."""
    rng = np.random.default_rng(5)
    for trial in range(8):
        p = rng.normal(size=(12, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        if trial % 4 == 3:
            p[:, 2] = np.abs(p[:, 2]) + 0.2  # one side only: not in closure
        w = contact_wrenches(0.03 * p, -p, np.zeros(3), 0.03)
        exact = wrench_epsilon(w)
        for enough in (1e-3, 0.5 * exact, 2.0 * exact + 1e-3):
            got = wrench_epsilon(w, enough=enough)
            assert got <= exact + 1e-12
            assert (got > enough) == (exact > enough)
            if exact <= enough:
                assert abs(got - exact) < 1e-12  # not sure early: the exact value
