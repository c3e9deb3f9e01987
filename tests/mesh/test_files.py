"""What load_mesh refuses before reading: non-regular files, oversized files and counts."""

import os
import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.mesh import load as mesh_load
from regiongrasp_cli.mesh.load import load_mesh

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "x.obj"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="is a FIFO, not a regular file"):
        load_mesh(fifo)


def test_a_device_and_a_symlink_loop_are_named(tmp_path):
    with pytest.raises(InputError, match="is a device"):
        load_mesh("/dev/null")
    loop = tmp_path / "loop.obj"
    loop.symlink_to(loop)
    with pytest.raises(InputError, match="symlink loop"):
        load_mesh(loop)
    with pytest.raises(InputError, match="mesh file not found"):
        load_mesh(tmp_path / "missing.obj")
    with pytest.raises(InputError, match="is a directory"):
        load_mesh(tmp_path)


def test_counts_over_the_limits_are_refused_before_parsing(tmp_path, monkeypatch):
    monkeypatch.setattr(mesh_load, "MAX_VERTICES", 100)
    path = tmp_path / "many.obj"
    path.write_text("v 0 0 0\n" * 101 + "f 1 2 3\n")
    with pytest.raises(InputError, match="has 101 vertices; the limit is 100"):
        load_mesh(path)
    monkeypatch.setattr(mesh_load, "MAX_FILE_BYTES", 1000)
    with pytest.raises(InputError, match="the limit is 0 MiB"):
        load_mesh(EXAMPLES / "box.obj")


def _binary_stl(path: Path, mesh: trimesh.Trimesh, header_count: int) -> Path:
    tri = mesh.triangles.astype("<f4")
    normals = mesh.face_normals.astype("<f4")
    with path.open("wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", header_count))
        for n, t in zip(normals, tri):
            f.write(n.tobytes() + t.tobytes() + b"\0\0")
    return path


@pytest.mark.parametrize("header_count", ["right", 0, 7])
def test_binary_stl_reads_like_trimesh_whatever_its_header_says(tmp_path, header_count):
    box = trimesh.load(EXAMPLES / "box.obj", force="mesh")
    count = len(box.faces) if header_count == "right" else header_count
    path = _binary_stl(tmp_path / "box.stl", box, count)
    ours = load_mesh(path)
    np.testing.assert_allclose(ours.vertices, box.triangles.reshape(-1, 3).astype(np.float32), rtol=0, atol=0)
    assert ours.faces.shape == (len(box.faces), 3)
    if header_count == "right":
        theirs = trimesh.load(path, process=False)
        np.testing.assert_array_equal(ours.vertices, theirs.vertices)
        np.testing.assert_array_equal(ours.faces, theirs.faces)
