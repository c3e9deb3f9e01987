"""The numpy OBJ reader gives what trimesh gives for plain files, and declines the rest."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import RegionGraspWarning
from regiongrasp_cli.mesh.load import load_mesh
from regiongrasp_cli.mesh.obj import read_plain_obj

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _trimesh_arrays(path):
    mesh = trimesh.load(path, process=False, maintain_order=True, skip_materials=True, group_material=False)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


PLAIN = {
    "comments_blank_lines": "# made by hand\n\nv 0 0 0\nv 1e-2 0 0\nv 0 0.01 0  \nv 0 0 0.01\n\nf 1 2 3\r\nf 1 3 4\n",
    "uv_and_normals": "o thing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
                      "s off\nf 1/1/1 2/2/1 3/3/1\nf 1//1 3//1 4//1\nf 2/3 4/1 3/2\n",
    "unused_and_duplicate_vertices": "v 5 5 5\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 1 0\nf 2 3 4\nf 2 3 5\n",
}
NOT_PLAIN = {
    "quad": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
    "vertex_colours": "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nf 1 2 3\n",
    "groups": "g a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "material": "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    "two_objects": "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 4 5 6\n",
    "indented": "v 0 0 0\nv 1 0 0\n  v 0 1 0\nf 1 2 3\n",
    "points_only": "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
    "index_past_the_end": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
}


@pytest.mark.parametrize("name", sorted(PLAIN))
def test_plain_files_read_like_trimesh(tmp_path, name):
    path = tmp_path / f"{name}.obj"
    path.write_text(PLAIN[name])
    ours = read_plain_obj(path)
    assert ours is not None
    want_v, want_f = _trimesh_arrays(path)
    np.testing.assert_array_equal(ours[0], want_v)
    np.testing.assert_array_equal(ours[1], want_f)


@pytest.mark.parametrize("name", ["mug", "box", "bottle"])
def test_examples_read_like_trimesh_and_load_the_same(name):
    path = EXAMPLES / f"{name}.obj"
    ours = read_plain_obj(path)
    want_v, want_f = _trimesh_arrays(path)
    np.testing.assert_array_equal(ours[0], want_v)
    np.testing.assert_array_equal(ours[1], want_f)
    loaded = load_mesh(path)
    np.testing.assert_array_equal(loaded.vertices, want_v)
    np.testing.assert_array_equal(loaded.faces, want_f)


@pytest.mark.parametrize("name", sorted(NOT_PLAIN))
def test_other_files_are_left_to_trimesh(tmp_path, name):
    path = tmp_path / f"{name}.obj"
    path.write_text(NOT_PLAIN[name])
    assert read_plain_obj(path) is None


def test_a_quad_file_still_loads_through_trimesh(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 0.05 0 0\nv 0.05 0.05 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 2 3 4\nf 1 2 5\n")
    with pytest.warns(RegionGraspWarning, match="wound inward or against"):  # faces 2 and 3 disagree at edge 1-2
        loaded = load_mesh(path)
    want_v, want_f = _trimesh_arrays(path)
    np.testing.assert_array_equal(np.sort(loaded.faces, axis=1), np.sort(want_f, axis=1))  # the same corners
    assert len(loaded.faces) == 3  # the quad triangulated, by trimesh


def test_relative_indices_are_the_vertices_before_the_face(tmp_path):
    path = tmp_path / "relative.obj"
    path.write_text("g a\nv 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf -3 -2 -1\ng b\nv 0 0 0.05\nf 1/1 -3 -1\n")
    with pytest.warns(RegionGraspWarning, match="1 of 2 faces"):  # both run 0 -> 1: one is turned
        mesh = load_mesh(path)
    assert len(mesh.vertices) == 4
    np.testing.assert_array_equal(np.sort(mesh.faces, axis=1), [[0, 1, 2], [0, 1, 3]])
    plain = tmp_path / "plain.obj"
    plain.write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf -3 -2 -1\nv 0 0 0.05\nf 1 -3 -1\n")
    np.testing.assert_array_equal(read_plain_obj(plain)[1], [[0, 1, 2], [0, 1, 3]])


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "latin-1"])
def test_obj_in_other_encodings_reads_like_utf8(tmp_path, encoding):
    text = (EXAMPLES / "box.obj").read_text()
    path = tmp_path / f"box-{encoding}.obj"
    path.write_bytes(("# caf\u00e9 \u00bd\n" + text).encode(encoding))
    ours, theirs = load_mesh(path), load_mesh(EXAMPLES / "box.obj")
    np.testing.assert_array_equal(ours.vertices, theirs.vertices)
    np.testing.assert_array_equal(ours.faces, theirs.faces)


def test_non_plain_obj_with_a_bom_goes_through_trimesh(tmp_path):
    path = tmp_path / "bom-groups.obj"
    path.write_bytes(("g part\n" + (EXAMPLES / "box.obj").read_text()).encode("utf-8-sig"))
    np.testing.assert_array_equal(load_mesh(path).faces, load_mesh(EXAMPLES / "box.obj").faces)
