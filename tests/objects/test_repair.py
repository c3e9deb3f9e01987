import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.objects.bundled import load_pybullet_mesh
from regiongrasp_cli.objects.repair import is_solid, make_solid


def test_a_closed_solid_is_left_alone():
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.03))
    out = make_solid(box)
    assert out.steps == () and out.mesh is box


def test_unmerged_vertices_are_merged():
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.03))
    soup = trimesh.Trimesh(box.vertices[box.faces].reshape(-1, 3), np.arange(36).reshape(12, 3), process=False)
    assert not soup.is_watertight
    out = make_solid(soup)
    assert is_solid(out.mesh) and out.mesh.volume == pytest.approx(0.05 * 0.04 * 0.03)


def test_overlapping_bodies_are_united():
    a = trimesh.creation.box(extents=(0.05, 0.02, 0.02))
    b = trimesh.creation.box(extents=(0.02, 0.05, 0.02))
    both = trimesh.util.concatenate([a, b])
    out = make_solid(both)
    assert is_solid(out.mesh) and out.mesh.body_count == 1
    assert out.mesh.volume == pytest.approx(2 * 0.05 * 0.02 * 0.02 - 0.02**3, rel=1e-6)


def test_an_open_box_is_closed_by_remeshing_or_filling():
    box = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    box.update_faces(np.arange(len(box.faces)) != 0)  # punch a hole
    assert not box.is_watertight
    out = make_solid(box)
    assert is_solid(out.mesh)
    assert out.mesh.volume == pytest.approx(box.convex_hull.volume, rel=0.05)


def test_a_flat_sheet_is_refused_with_a_reason():
    sheet = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], [[0, 1, 2], [1, 3, 2]])
    with pytest.raises(InputError, match="sheet|volume|watertight|degenerate"):
        make_solid(sheet, "sheet.obj")


def test_pybullet_random_object_is_made_solid():
    out = make_solid(load_pybullet_mesh("pb-random", 3))
    assert is_solid(out.mesh)
