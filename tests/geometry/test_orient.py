import numpy as np
import pytest
import trimesh

from regiongrasp_cli.geometry.orient import orient_outward


def _volume(vertices, faces) -> float:
    return float(trimesh.Trimesh(vertices, faces, process=False).volume)


def _consistent(vertices, faces) -> bool:
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.merge_vertices()
    return bool(mesh.is_winding_consistent)


def test_an_outward_mesh_is_returned_as_it_is():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    faces, flipped = orient_outward(sphere.vertices, sphere.faces)
    assert flipped == 0 and np.array_equal(faces, sphere.faces)


def test_an_inside_out_box_is_turned_outward():
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.04))
    inverted = box.faces[:, ::-1]
    assert _volume(box.vertices, inverted) < 0
    faces, flipped = orient_outward(box.vertices, inverted)
    assert flipped == len(box.faces)
    assert np.array_equal(faces, box.faces)  # the columns reversed back, rows in order


@pytest.mark.parametrize("seed", [0, 1])
def test_faces_wound_against_their_neighbours_are_turned(seed):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    rng = np.random.default_rng(seed)
    wrong = rng.random(len(sphere.faces)) < 0.3
    wrong[0] = seed == 1  # the walk's first face wound wrongly too: the piece comes out inside out, then turned
    mixed = np.where(wrong[:, None], sphere.faces[:, ::-1], sphere.faces)
    faces, flipped = orient_outward(sphere.vertices, mixed)
    assert flipped == wrong.sum()
    assert np.array_equal(faces, sphere.faces)


def test_a_triangle_soup_is_welded_for_adjacency_and_keeps_its_vertices():
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.04))
    soup_v = box.vertices[box.faces[:, ::-1]].reshape(-1, 3)  # every face its own corners, inside out
    soup_f = np.arange(len(soup_v)).reshape(-1, 3)
    faces, flipped = orient_outward(soup_v, soup_f)
    assert flipped == len(soup_f)
    assert _volume(soup_v, faces) > 0


def test_only_the_inverted_body_of_two_is_turned():
    a = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    b = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    b.apply_translation((0.1, 0, 0))
    vertices = np.vstack([a.vertices, b.vertices])
    faces = np.vstack([a.faces, b.faces[:, ::-1] + len(a.vertices)])
    out, flipped = orient_outward(vertices, faces)
    assert flipped == len(b.faces)
    assert np.array_equal(out[: len(a.faces)], a.faces)
    assert _consistent(vertices, out) and _volume(vertices, out) > 0


def test_an_open_flat_patch_is_left_as_wound():
    grid = trimesh.creation.box(extents=(0.1, 0.1, 0.01))
    top = grid.faces[grid.face_normals[:, 2] > 0.9]  # one face of the box: open, flat
    for faces in (top, top[:, ::-1]):
        out, flipped = orient_outward(grid.vertices, faces)
        assert flipped == 0 and np.array_equal(out, faces)


def test_a_consistent_mesh_split_by_t_junctions_is_left_as_wound():
    """Subdividing only a tube's inner wall leaves T-junctions along its rims: the wall is an
    open piece of its own, concave and facing out; it must not be turned inward."""
    tube = trimesh.creation.annulus(r_min=0.03, r_max=0.04, height=0.08)
    radius = np.linalg.norm(tube.triangles_center[:, :2], axis=1)
    inner = np.flatnonzero((radius < 0.033) & (np.abs(tube.face_normals[:, 2]) < 0.5))
    split = tube.subdivide(face_index=inner)
    faces, flipped = orient_outward(split.vertices, split.faces)
    assert flipped == 0
    inverted, turned = orient_outward(split.vertices, split.faces[:, ::-1])
    assert turned == len(split.faces) and np.array_equal(inverted, split.faces)


def test_more_than_46k_faces_are_walked_without_overflow():
    """The walk's face keys exceed int32 past 46 341 faces (csgraph returns int32 indices)."""
    sphere = trimesh.creation.icosphere(subdivisions=6)  # 81 920 faces
    wrong = np.zeros(len(sphere.faces), dtype=bool)
    wrong[[12345, 70000]] = True
    faces, flipped = orient_outward(sphere.vertices, np.where(wrong[:, None], sphere.faces[:, ::-1], sphere.faces))
    assert flipped == 2 and np.array_equal(faces, sphere.faces)
