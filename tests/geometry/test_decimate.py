"""Vertex-clustering decimation for drawing large meshes."""

import numpy as np
import trimesh

from regiongrasp_cli.geometry.decimate import cluster_decimate


def test_a_fine_sphere_keeps_its_shape_and_orientation_within_the_budget():
    m = trimesh.creation.icosphere(subdivisions=6, radius=0.05)  # 81920 faces
    v, f, w = cluster_decimate(m.vertices, m.faces, 5000, values=m.vertices[:, 2])
    assert len(f) <= 5000 < len(m.faces)
    t = trimesh.Trimesh(v, f, process=False)
    r = np.linalg.norm(v, axis=1)
    assert np.abs(r - 0.05).max() < 0.003  # vertices stay near the surface (cell means)
    assert abs(t.area / m.area - 1) < 0.05
    assert ((t.face_normals * t.triangles_center).sum(1) > 0).all()  # every face still faces out
    assert np.abs(w - v[:, 2]).max() < 0.003  # averaged values follow their merged vertices


def test_a_mesh_within_the_budget_is_returned_unchanged():
    m = trimesh.creation.box()
    v, f, w = cluster_decimate(m.vertices, m.faces, 100)
    assert np.array_equal(v, m.vertices) and np.array_equal(f, m.faces) and w is None
