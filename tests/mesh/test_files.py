"""What load_mesh refuses before reading: non-regular files, oversized files and counts."""

import os
from pathlib import Path

import pytest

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
