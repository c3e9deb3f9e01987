"""mesh_from_arrays: arrays pass the checks a file's geometry passes."""

from pathlib import Path

import numpy as np
import pytest

from regiongrasp_cli.errors import InputError, RegionGraspWarning
from regiongrasp_cli.mesh import load_mesh, mesh_from_arrays

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"


def test_arrays_of_a_file_are_that_file():
    loaded = load_mesh(MUG)
    mesh = mesh_from_arrays(loaded.vertices.tolist(), loaded.faces.astype(np.int32))
    assert mesh.faces.dtype == np.int64 and not mesh.is_point_cloud and mesh.scale == 1.0
    np.testing.assert_array_equal(mesh.vertices, loaded.vertices)
    np.testing.assert_array_equal(mesh.faces, loaded.faces)
    assert mesh.sha256 != mesh_from_arrays(loaded.vertices, loaded.faces[::-1]).sha256  # keyed by content
    cloud = mesh_from_arrays(loaded.vertices, None)
    assert cloud.is_point_cloud and cloud.path.name == "mesh arrays"


def test_units_scale_and_warn():
    loaded = load_mesh(MUG)
    with pytest.warns(RegionGraspWarning, match="--units cm"):
        mesh = mesh_from_arrays(loaded.vertices * 100, loaded.faces)  # centimetres read as metres
    assert mesh_from_arrays(loaded.vertices * 100, loaded.faces, units="cm").scale == 0.01 and mesh.scale == 1.0


@pytest.mark.parametrize("vertices, faces, message", [
    (np.zeros((5, 2)), None, r"\(V, 3\)"),
    ([[0, 0, "x"]], None, "numbers"),
    (np.zeros((0, 3)), np.zeros((1, 3), int), "no vertices"),
    (np.full((40, 3), np.inf), None, "NaN or infinite"),
    (np.random.default_rng(0).random((10, 3)), None, "only 10 points"),
    (np.eye(3), np.array([[0, 1, 2.0]]), "integer"),
    (np.eye(3), np.array([[0, 1, 3]]), "missing vertices"),
    (np.eye(3), np.array([[0, 1, 1]]), "degenerate"),
    (np.eye(3), np.zeros((0, 3), int), "faces=None"),
])
def test_bad_arrays_are_one_input_error(vertices, faces, message):
    with pytest.raises(InputError, match=message):
        mesh_from_arrays(vertices, faces)
