"""Writing results safely: checks before work starts, atomic writes, coloured point clouds.

Nothing is written in place: a file is written next to its target under a temporary name and
renamed over it, so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError


def check_output_file(path: str | Path, overwrite: bool, option: str = "--out") -> Path:
    """Refuse, before any work, an output file that exists (without overwrite) or cannot be written."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path} is a directory; give a file name")
    if path.exists() and not overwrite:
        raise InputError(f"{option} {path} already exists; pass --overwrite to replace it")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(f"{option} folder {parent} is not writable")
    return path


def default_mode(directory: bool = False) -> int:
    """The permissions a plain open()/mkdir() would give under the current umask
    (mkstemp and mkdtemp make 0600 / 0700, too private for results meant to be shared)."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write `data` to `path` via a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, default_mode())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise InputError(f"cannot write {path}: {exc.strerror or exc}") from exc
        raise


def point_cloud_ply(points: np.ndarray, normals: np.ndarray, colors: np.ndarray) -> bytes:
    """A binary little-endian PLY of (N, 3) points, (N, 3) normals and (N, 3) uint8 colours."""
    n = len(points)
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by regiongrasp\n"
        f"element vertex {n}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    row = np.dtype([("p", "<f4", 3), ("n", "<f4", 3), ("c", "u1", 3)])
    body = np.empty(n, dtype=row)
    body["p"], body["n"], body["c"] = points, normals, colors
    return header.encode("ascii") + body.tobytes()
