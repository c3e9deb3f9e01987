"""Per-grasp geometric metrics against shapes whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.geometry.distance import signed_distance
from regiongrasp_cli.metrics import (
    ObjectGeometry,
    ObjectOccupancy,
    condition_ratio,
    contact_area,
    finger_contact,
    interpenetration_volume,
    interpenetration_volume_naive,
    penetration_depth,
    region_contact,
    vertex_areas,
)

from tests.metrics.shapes import box, slab, table as make_table


def lens_volume(radius: float, d: float) -> float:
    """Volume of the intersection of two balls of equal radius with centres d apart."""
    return math.pi * (4 * radius + d) * (2 * radius - d) ** 2 / 12.0


def test_signed_distance_is_negative_inside():
    cube = box((0.02, 0.02, 0.02))
    sd = signed_distance(np.array([[0, 0, 0], [0, 0, 0.015], [0, 0, 0.009]]), cube.vertices, cube.faces)
    np.testing.assert_allclose(sd, [-0.01, 0.005, -0.001], atol=1e-9)


def test_iv_two_spheres_matches_lens_volume_within_5_percent():
    r, d = 0.02, 0.015
    a = trimesh.creation.icosphere(subdivisions=4, radius=r)
    b = trimesh.creation.icosphere(subdivisions=4, radius=r)
    b.apply_translation([d, 0, 0])
    iv = interpenetration_volume(a.vertices, a.faces, b.vertices, b.faces)
    expected = lens_volume(r, d) * 1e6
    assert iv == pytest.approx(expected, rel=0.05)
    assert iv == pytest.approx(interpenetration_volume_naive(a.vertices, a.faces, b.vertices, b.faces), abs=2e-3)


def test_occupancy_counts_the_object_volume():
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.02)
    occ = ObjectOccupancy.build(ball.vertices, ball.faces)
    assert occ.volume_cm3() == pytest.approx(ball.volume * 1e6, rel=0.01)
    # A hand that swallows the whole object: IV is the object's volume on the lattice.
    big = trimesh.creation.box((0.06, 0.06, 0.06))
    assert interpenetration_volume(big.vertices, big.faces, ball.vertices, ball.faces, occupancy=occ) == pytest.approx(
        occ.volume_cm3(), abs=1e-9)


def test_iv_boxes_exact_and_disjoint_zero():
    a = box((0.04, 0.04, 0.04))
    b = box((0.04, 0.04, 0.04), (0.025, 0.0, 0.0))  # overlap 1.5 x 4 x 4 cm = 24 cm^3
    assert interpenetration_volume(a.vertices, a.faces, b.vertices, b.faces) == pytest.approx(24.0, rel=1e-3)
    c = box((0.04, 0.04, 0.04), (0.05, 0.0, 0.0))
    assert interpenetration_volume(a.vertices, a.faces, c.vertices, c.faces) == 0.0


@pytest.mark.parametrize("gap, in_contact, depth_cm, iv_cm3", [(0.0, True, 0.0, 0.0), (0.003, True, 0.0, 0.0), (-0.003, True, 0.3, 4.8), (0.006, False, 0.0, 0.0)])
def test_slab_on_off_into_table(gap, in_contact, depth_cm, iv_cm3):
    table = make_table()
    hand = slab(gap)
    sd = signed_distance(hand.vertices, table.vertices, table.faces)
    areas = vertex_areas(hand.vertices, hand.faces)
    # Bottom vertices in contact: the bottom face plus half of each 4 x 1 cm side = 24 cm^2.
    assert contact_area(sd, areas) == pytest.approx(24.0 if in_contact else 0.0, abs=1e-6)
    assert penetration_depth(sd) == pytest.approx(depth_cm, abs=1e-6)
    bottom = np.flatnonzero(hand.vertices[:, 2] < gap + 1e-9)
    top = np.flatnonzero(hand.vertices[:, 2] > gap + 1e-9)
    assert finger_contact(sd, {"bottom": bottom, "top": top}) == {"bottom": in_contact, "top": False}
    iv = interpenetration_volume(hand.vertices, hand.faces, table.vertices, table.faces)
    assert iv == pytest.approx(iv_cm3, abs=0.01)


def test_vertex_areas_sum_to_surface_area():
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.03)
    assert vertex_areas(sphere.vertices, sphere.faces).sum() == pytest.approx(sphere.area)


def _plane_cloud():
    xs = np.linspace(-0.05, 0.05, 21)
    pts = np.stack(np.meshgrid(xs, xs, [0.0], indexing="ij"), -1).reshape(-1, 3)
    region = np.flatnonzero(pts[:, 0] < -0.02)
    mask = np.zeros(len(pts), bool)
    mask[region] = True
    return pts, cKDTree(pts), mask


def test_cr_one_and_zero_and_half():
    pts, tree, mask = _plane_cloud()
    pulp_in = np.array([[-0.04, y, 0.002] for y in (-0.01, 0.0, 0.01)])
    pulp_out = pulp_in + [0.06, 0, 0]
    assert condition_ratio(pulp_in, tree, mask) == 1.0
    assert condition_ratio(pulp_out, tree, mask) == 0.0
    # Two pulp vertices with the same nearest point count once (the paper's set union).
    mixed = np.array([[-0.04, 0.0, 0.002], [-0.04, 0.0001, 0.002], [0.04, 0.0, 0.002]])
    assert condition_ratio(mixed, tree, mask) == pytest.approx(0.5)


def test_region_contact_needs_both_distance_and_region():
    pts, tree, mask = _plane_cloud()
    pulp = np.array([[-0.04, 0.0, 0.003], [0.04, 0.0, 0.001]])
    assert region_contact(pulp, np.array([0.003, 0.001]), tree, mask)
    assert not region_contact(pulp, np.array([0.008, 0.001]), tree, mask)  # the in-region vertex is far
    assert region_contact(pulp, np.array([-0.002, 0.001]), tree, mask)  # inside counts as contact


def test_object_geometry_refuses_point_cloud():
    with pytest.raises(InputError, match="point cloud"):
        ObjectGeometry.build(np.zeros((5, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((5, 3)), np.arange(2))


def test_occupancy_cache_file_round_trip(tmp_path):
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.02)
    pts = np.asarray(ball.vertices)
    path = tmp_path / "occ.npz"
    first = ObjectGeometry.build(ball.vertices, ball.faces, pts, np.arange(3)).occupancy(cache_file=str(path))
    assert path.is_file()
    again = ObjectGeometry.build(ball.vertices, ball.faces, pts, np.arange(3)).occupancy(cache_file=str(path))
    assert again.volume_cm3() == first.volume_cm3()
    for a, b in zip(first.all_inside, again.all_inside):
        assert np.array_equal(a, b)
    path.write_bytes(b"not an npz")  # a damaged cache is rebuilt, not trusted
    rebuilt = ObjectGeometry.build(ball.vertices, ball.faces, pts, np.arange(3)).occupancy(cache_file=str(path))
    assert rebuilt.volume_cm3() == first.volume_cm3()


@pytest.mark.parametrize("shape", ["sphere", "overlapping_boxes", "open_box"])
def test_mesh_distance_equals_libigl_signed_distance_bit_for_bit(shape):
    """MeshDistance keeps libigl's trees between queries and must give exactly its
    signed_distance (winding sign): meshes closed, self-overlapping (winding 2) and open."""
    import trimesh

    from regiongrasp_cli.geometry.distance import MeshDistance, signed_distance

    if shape == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    elif shape == "overlapping_boxes":
        mesh = trimesh.util.concatenate([trimesh.creation.box((0.04, 0.04, 0.04)),
                                         trimesh.creation.box((0.04, 0.02, 0.02), trimesh.transformations.translation_matrix((0.02, 0, 0)))])
    else:
        mesh = trimesh.creation.box((0.04, 0.04, 0.04))
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[2:], process=False)  # one side missing
    rng = np.random.default_rng(0)
    q = np.concatenate([rng.uniform(-0.05, 0.05, (4000, 3)),
                        np.asarray(mesh.vertices) + rng.normal(0, 1e-4, (len(mesh.vertices), 3)),
                        np.asarray(mesh.vertices)])  # on the surface: d = 0
    ref = signed_distance(q, mesh.vertices, mesh.faces, "winding")
    md = MeshDistance(mesh.vertices, mesh.faces)
    assert np.array_equal(md.signed_distance(q), ref)
    assert np.array_equal(md.signed_distance(q[::7]), ref[::7])  # trees reused
    assert np.array_equal(md.negative(q), ref < 0)
    assert (ref < 0).any() and (ref > 0).any()
