import warnings

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError, RegionGraspWarning
from regiongrasp_cli.mesh.load import load_mesh


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl", ".off", ".glb", ".gltf"])
def test_every_format_loads_the_same_surface(tmp_path, box_mesh, suffix):
    path = tmp_path / f"box{suffix}"
    box_mesh.export(path)
    loaded = load_mesh(path)
    assert not loaded.is_point_cloud
    assert len(loaded.sha256) == 64
    np.testing.assert_allclose(loaded.trimesh.bounds, box_mesh.bounds, atol=1e-6)
    assert loaded.trimesh.area == pytest.approx(box_mesh.area, rel=1e-5)


def test_obj_keeps_the_file_vertex_order(tmp_path):
    path = tmp_path / "tri.obj"
    # Vertex 0 is unused and duplicates exist: a merging loader would renumber them.
    path.write_text("v 0.09 0.09 0.09\nv 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0\nf 2 3 4\nf 5 4 3\n")
    loaded = load_mesh(path)
    np.testing.assert_allclose(loaded.vertices[0], (0.09, 0.09, 0.09))
    np.testing.assert_allclose(loaded.vertices[4], (0, 0, 0))
    assert loaded.faces.tolist() == [[1, 2, 3], [4, 3, 2]]


def test_scene_geometries_are_merged_with_their_transforms(tmp_path):
    a = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    b = trimesh.creation.icosphere(radius=0.01)
    scene = trimesh.Scene()
    scene.add_geometry(a, node_name="a")
    scene.add_geometry(b, node_name="b", transform=trimesh.transformations.translation_matrix((0.1, 0, 0)))
    path = tmp_path / "scene.glb"
    scene.export(path)
    loaded = load_mesh(path)
    assert len(loaded.faces) == len(a.faces) + len(b.faces)
    assert loaded.vertices[:, 0].max() == pytest.approx(0.11, abs=1e-6)


def test_ply_point_cloud_has_no_faces_and_refuses_surface_use(tmp_path):
    points = np.random.default_rng(0).normal(size=(500, 3)) * 0.03
    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(points).export(path)
    loaded = load_mesh(path)
    assert loaded.is_point_cloud
    with pytest.raises(InputError, match="point cloud"):
        loaded.require_surface("the contact metric")


@pytest.mark.parametrize("units,scale", [("m", 1.0), ("cm", 0.01), ("mm", 0.001)])
def test_units_scale_to_metres(tmp_path, units, scale):
    box = trimesh.creation.box(extents=(8, 6, 4))  # 8 cm as numbers in the file
    path = tmp_path / "box.stl"
    (box.apply_scale(0.01 / scale)).export(path)
    loaded = load_mesh(path, units=units)
    np.testing.assert_allclose(np.ptp(loaded.vertices_m, axis=0), (0.08, 0.06, 0.04), rtol=1e-6)


def test_a_mesh_in_millimetres_read_as_metres_warns_with_the_fix(tmp_path):
    path = tmp_path / "mm.obj"
    trimesh.creation.box(extents=(80, 60, 40)).export(path)
    with pytest.warns(RegionGraspWarning, match="--units mm"):
        load_mesh(path)


def test_a_plausible_mesh_does_not_warn(box_obj):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_mesh(box_obj)


def _write(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


@pytest.mark.parametrize(
    "name,content,message",
    [
        ("empty.obj", "", "empty"),
        ("nothing.obj", "# only a comment\n", "no geometry|empty|cannot read"),
        ("nan.obj", "v nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", "NaN"),
        ("inf.obj", "v inf 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", "NaN or infinite"),
        ("flat.obj", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "degenerate"),
        ("garbage.stl", b"\x00\x01\x02garbage" * 3, "cannot read|empty|no geometry"),
        ("garbage.glb", b"glTF\x02\x00\x00\x00\xff\xff", "cannot read"),
        ("cut.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", "cannot read|empty|no geometry"),
    ],
)
def test_broken_files_give_one_line_input_errors(tmp_path, name, content, message):
    with pytest.raises(InputError, match=message) as info:
        load_mesh(_write(tmp_path, name, content))
    assert "\n" not in str(info.value)


def test_missing_directory_and_unknown_extension(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_mesh(tmp_path / "nope.obj")
    with pytest.raises(InputError, match="directory"):
        load_mesh(tmp_path)
    with pytest.raises(InputError, match="unsupported mesh format"):
        load_mesh(_write(tmp_path, "mesh.xyz", "1 2 3\n"))
    with pytest.raises(InputError, match="--units"):
        load_mesh(_write(tmp_path, "a.obj", "v 0 0 0\n"), units="inch")


def test_an_inside_out_mesh_is_turned_outward_with_a_warning(tmp_path):
    import trimesh

    box = trimesh.creation.box(extents=(0.08, 0.06, 0.04))
    path = tmp_path / "inside-out.obj"
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in box.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in box.faces[:, ::-1]]
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(RegionGraspWarning, match="12 of 12 faces were wound inward"):
        loaded = load_mesh(path)
    assert np.allclose(loaded.vertices, box.vertices, atol=1e-6)  # vertex order kept: --point-index holds
    assert np.array_equal(loaded.faces, box.faces)
