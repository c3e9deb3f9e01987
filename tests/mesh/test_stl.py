"""STL reading: a binary STL by numpy whatever its header says, equal corners welded into
vertices numbered by first appearance, the same for binary and ASCII (what --point-index counts)."""

import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.mesh.load import load_mesh
from regiongrasp_cli.mesh.stl import weld_corners

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _binary_stl(path: Path, triangles: np.ndarray, header_count: int) -> Path:
    """(F, 3, 3) corners as a binary STL (zero normals) whose header says `header_count`."""
    with path.open("wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", header_count))
        for t in np.asarray(triangles, dtype="<f4"):
            f.write(b"\0" * 12 + t.tobytes() + b"\0\0")
    return path


def _naive_weld(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference: a dict from corner value to the number of its first appearance."""
    ids: dict[tuple, int] = {}
    index = [ids.setdefault(tuple(float(x) + 0.0 for x in c), len(ids)) for c in corners]
    return np.array(list(ids), dtype=np.float64).reshape(-1, 3), np.array(index, dtype=np.int64).reshape(-1, 3)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_weld_matches_the_naive_reference(dtype):
    rng = np.random.default_rng(3)
    corners = rng.integers(-2, 3, size=(3 * 400, 3)).astype(dtype) * dtype(0.25)
    corners[5] = -0.0  # equals +0.0: one vertex
    corners[7] = 0.0
    vertices, faces = weld_corners(corners)
    ref_vertices, ref_faces = _naive_weld(corners)
    np.testing.assert_array_equal(vertices, ref_vertices)
    np.testing.assert_array_equal(faces, ref_faces)
    np.testing.assert_array_equal(vertices[faces].reshape(-1, 3), corners.astype(np.float64) + 0.0)


@pytest.mark.parametrize("header_count", ["right", 0, 7])
def test_binary_stl_is_the_same_surface_whatever_its_header_says(tmp_path, header_count):
    box = trimesh.load(EXAMPLES / "box.obj", force="mesh", process=False)
    count = len(box.faces) if header_count == "right" else header_count
    ours = load_mesh(_binary_stl(tmp_path / "box.stl", box.triangles, count))
    np.testing.assert_array_equal(ours.vertices[ours.faces], box.triangles.astype(np.float32))
    corners = box.triangles.reshape(-1, 3).astype(np.float32)
    assert len(ours.vertices) == len(np.unique(corners, axis=0)) < len(corners)  # welded


def test_stl_vertices_are_numbered_by_first_appearance(tmp_path):
    # Two faces sharing an edge, written so that the shared corners come last in face 2.
    triangles = np.array([[[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]],
                          [[0.05, 0.05, 0], [0, 0.05, 0], [0.05, 0, 0]]])
    loaded = load_mesh(_binary_stl(tmp_path / "two.stl", triangles, 2))
    assert loaded.faces.tolist() == [[0, 1, 2], [3, 2, 1]]
    np.testing.assert_allclose(loaded.vertices[3], (0.05, 0.05, 0), atol=1e-7)
    ascii_path = tmp_path / "two_ascii.stl"
    trimesh.Trimesh(triangles.reshape(-1, 3), np.arange(6).reshape(2, 3), process=False).export(ascii_path, file_type="stl_ascii")
    ascii = load_mesh(ascii_path)
    np.testing.assert_array_equal(ascii.faces, loaded.faces)
    np.testing.assert_allclose(ascii.vertices, loaded.vertices, atol=1e-7)


def test_point_index_on_an_stl_counts_welded_vertices(tmp_path, box_mesh):
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    path = _binary_stl(tmp_path / "box.stl", box_mesh.triangles, len(box_mesh.faces))
    loaded = load_mesh(path)
    assert len(loaded.vertices) == 8  # a box's corners, not 3 x 12
    obj = prepare_object(loaded)
    by_index = select_region(obj, point_index=7)
    by_centre = select_region(obj, center=tuple(loaded.vertices[7]))
    assert by_index.point_ids.tolist() == by_centre.point_ids.tolist()
    with pytest.raises(InputError, match="has 8 vertices"):
        select_region(obj, point_index=8)
