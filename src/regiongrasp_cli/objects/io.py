"""Write object meshes to disk atomically (temp file in the target folder, then rename)."""

from __future__ import annotations

import os
from pathlib import Path

import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.outputs import atomic_write_bytes

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".off")


def export_mesh(mesh: trimesh.Trimesh, path: str | os.PathLike) -> Path:
    """Write `mesh` to `path` (format from the suffix); nothing half-written on failure."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"cannot write {path.name!r}: use one of {', '.join(MESH_SUFFIXES)}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder does not exist: {folder}")
    if suffix == ".obj":
        data = trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_color=False,
                                               include_texture=False, digits=7, header=None)
        payload = data.encode("utf-8")
    else:
        payload = mesh.export(file_type=suffix[1:])
        payload = payload.encode("utf-8") if isinstance(payload, str) else payload
    atomic_write_bytes(path, payload)
    return path
