"""Writing results safely: checks before work starts, atomic writes, coloured point clouds.

Nothing is written in place: a file (`atomic_path`, `atomic_write_bytes`, `atomic_savez`, and
`save_cache_npz` for caches) or a
folder (`atomic_folder`) is written next to its target under a temporary name and renamed
over it, so an interrupted run never leaves a half-written file and a concurrent one never
sees one. A full disk or unwritable folder is one InputError line; nothing is left behind.

Positions far from their origin for their size (`far_from_origin`: a mesh 1,000 km out) keep
their precision in every file written here: float64 in npz and PLY, 17 digits in OBJ, and a
GLB node translation in float64 with float32 positions relative to it.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

from regiongrasp_cli.errors import InputError

FLOAT32_REACH = 16.0
"""float32 positions keep a millionth of an object's size (2**-24 x 16 < 1e-6) within 16 of its
sizes (bounding-box diagonals) from the origin; farther out, they are written in float64."""


def far_from_origin(points: np.ndarray) -> bool:
    """Whether (..., 3) positions lie farther than FLOAT32_REACH of their own sizes from the
    origin, so that float32 would lose more than a millionth of their size."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(p):
        return False
    size = float(np.linalg.norm(np.ptp(p, axis=0)))
    return float(np.abs(p).max()) > FLOAT32_REACH * size


def position_dtype(points: np.ndarray) -> type:
    """np.float32 for positions near their origin (`far_from_origin`), else np.float64."""
    return np.float64 if far_from_origin(points) else np.float32


def obj_float_format(vertices: np.ndarray) -> str:
    """The printf format of one OBJ coordinate of (V, 3) `vertices`: float32's 7 significant
    digits, or float64's 17 for positions `far_from_origin`."""
    return "%.17g" if far_from_origin(vertices) else "%.7g"


def check_output_file(path: str | Path, overwrite: bool, option: str = "--out",
                      suffix: tuple[str, str] | None = None) -> Path:
    """Refuse, before any work, an output file that exists (without overwrite) or cannot be
    written. suffix: (".ply", "a PLY point cloud"), the one file format written there; a
    name with another suffix is refused rather than given bytes it does not name."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path} is a directory; give a file name")
    if suffix is not None:
        check_suffix(path, *suffix, option=option)
    if path.exists() and not overwrite:
        raise InputError(f"{option} {path} already exists; pass --overwrite to replace it")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(f"{option} folder {parent} is not writable")
    return path


def check_suffix(path: str | Path, suffix: str, what: str, option: str = "--out") -> Path:
    """InputError unless `path` ends in `suffix` (".png"), the format `what` ("a PNG image")
    written there: a name must not promise a format its bytes are not."""
    path = Path(path)
    if path.suffix.lower() != suffix:
        raise InputError(f"{option} {path}: this writes {what}, not {path.suffix or 'a file without a suffix'}; "
                         f"give a {suffix} file name")
    return path


def default_mode(directory: bool = False) -> int:
    """The permissions a plain open()/mkdir() would give under the current umask
    (mkstemp and mkdtemp make 0600 / 0700, too private for results meant to be shared)."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def _cannot_write(path: Path, exc: OSError) -> InputError:
    return InputError(f"cannot write {path}: {exc.strerror or exc}")


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp", mode: int | None = None) -> Iterator[Path]:
    """A temporary file name next to `path` for a writer that wants a path (np.savez,
    torch.save, safetensors); on success it is flushed to disk and renamed over `path`.

    On any failure the temporary file is removed and `path` is untouched; an OSError (full
    disk, read-only folder) becomes a one-line InputError. `suffix` keeps writers that add
    their own extension (np.savez adds .npz) from writing elsewhere."""
    path = Path(path)
    tmp: Path | None = None
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent if str(path.parent) else ".")
        os.close(fd)
        tmp = Path(name)
        yield tmp
        _fsync_path(tmp)
        os.chmod(tmp, default_mode() if mode is None else mode)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise _cannot_write(path, exc) from exc
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes, mode: int | None = None) -> None:
    """Write `data` to `path` via a temporary file in the same folder and a rename."""
    with atomic_path(path, mode=mode) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savez(path: str | Path, arrays: dict, compressed: bool = True, mode: int | None = None) -> None:
    """np.savez(_compressed) of `arrays` to `path`, atomically (no pickled objects allowed)."""
    import numpy as np

    for name, value in arrays.items():
        if np.asarray(value).dtype.kind == "O":
            raise ValueError(f"{name}: object arrays would be pickled; store numbers or strings")
    with atomic_path(path, suffix=".npz", mode=mode) as tmp:
        with open(tmp, "wb") as f:
            (np.savez_compressed if compressed else np.savez)(f, **arrays)


def save_cache_npz(path: str | Path, arrays: dict, compressed: bool = True) -> None:
    """`atomic_savez` into a cache: the folder is made if need be, and a cache that cannot be
    written is skipped (it only costs time to rebuild)."""
    try:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        atomic_savez(path, arrays, compressed=compressed)
    except (OSError, InputError):
        pass


class FolderTaken(InputError):
    """The target folder appeared (complete) while this one was being written."""


def publish_folder(tmp: str | Path, path: str | Path, overwrite: bool = False) -> None:
    """Rename the complete folder `tmp` to `path` in one step.

    - `path` absent (or an empty folder): renamed into place.
    - `path` non-empty and overwrite: the old folder is moved aside first, then removed.
    - `path` non-empty without overwrite, or filled by a concurrent writer in between:
      FolderTaken; `tmp` is left for the caller to remove. Readers never see a partial folder.
    """
    tmp, path = Path(tmp), Path(path)
    old = None
    try:
        if overwrite and path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.resolve().parent))
            try:
                os.replace(path, old / "previous")
            except FileNotFoundError:  # a concurrent overwrite moved it first
                pass
        try:
            os.replace(tmp, path)
        except OSError as exc:
            if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                raise FolderTaken(f"{path} was written by another run meanwhile; this run's result was not kept") from None
            raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


STALE_S = 24 * 3600  # a write in progress older than this was left by a killed process


def sweep_stale(parent: Path, prefix: str) -> None:
    """Remove `prefix*.partial` / `prefix*.old` folders in `parent` untouched for STALE_S
    (what a SIGKILL leaves; caught signals clean up at once). Best effort."""
    import time

    try:
        entries = list(Path(parent).iterdir())
    except OSError:
        return
    now = time.time()
    for entry in entries:
        if entry.name.startswith(prefix) and entry.name.endswith((".partial", ".old")):
            try:
                if entry.is_dir() and not entry.is_symlink() and now - entry.stat().st_mtime > STALE_S:
                    shutil.rmtree(entry, ignore_errors=True)
            except OSError:
                pass


@contextmanager
def atomic_folder(path: str | Path, overwrite: bool = False, *, prefix: str | None = None) -> Iterator[Path]:
    """A temporary sibling folder to fill; published with `publish_folder` when the block
    ends without error, removed otherwise. OSError -> one-line InputError."""
    path = Path(path)
    tmp: Path | None = None
    try:
        sweep_stale(path.resolve().parent, prefix or f".{path.name}.")
        tmp = Path(tempfile.mkdtemp(prefix=prefix or f".{path.name}.", suffix=".partial", dir=path.resolve().parent))
        os.chmod(tmp, default_mode(directory=True))
        yield tmp
        publish_folder(tmp, path, overwrite)
        tmp = None
    except OSError as exc:
        raise _cannot_write(path, exc) from exc
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def point_cloud_ply(points: np.ndarray, normals: np.ndarray, colors: np.ndarray) -> bytes:
    """A binary little-endian PLY of (N, 3) points, (N, 3) normals and (N, 3) uint8 colours
    (points in float32, or float64 when `far_from_origin`)."""
    n = len(points)
    wide = far_from_origin(points)
    kind = "double" if wide else "float"
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by regiongrasp\n"
        f"element vertex {n}\n"
        f"property {kind} x\nproperty {kind} y\nproperty {kind} z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    row = np.dtype([("p", "<f8" if wide else "<f4", 3), ("n", "<f4", 3), ("c", "u1", 3)])
    body = np.empty(n, dtype=row)
    body["p"], body["n"], body["c"] = points, normals, colors
    return header.encode("ascii") + body.tobytes()


def scene_glb(parts: list[tuple[str, np.ndarray, np.ndarray | None, np.ndarray]]) -> bytes:
    """A binary glTF 2.0 scene (GLB) of named parts, each one node with one mesh.

    parts : (name, (V, 3) vertices, (F, 3) faces or None for a point cloud, (V, 4) uint8 RGBA
    vertex colours). Positions are float32, indices uint32, colours normalised uint8
    (COLOR_0); no normals (viewers shade flat) and no materials (glTF's default). Parts
    `far_from_origin` together are stored relative to their bounding box's centre, which each
    node's translation (float64 JSON) adds back. Parts given
    the very same faces or colours array object share one accessor (every hand of a run).
    Written by numpy and json alone: trimesh's exporter costs its ~0.4 s import."""
    blobs: list[bytes] = []
    offset = 0
    views: list[dict] = []
    accessors: list[dict] = []
    shared: dict[int, int] = {}

    def add(array: np.ndarray, accessor: dict, key: object | None = None) -> int:
        nonlocal offset
        if key is not None and id(key) in shared:
            return shared[id(key)]
        data = np.ascontiguousarray(array).tobytes()
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data)})
        pad = (-len(data)) % 4
        blobs.append(data + b"\0" * pad)
        offset += len(data) + pad
        accessors.append({**accessor, "bufferView": len(views) - 1})
        if key is not None:
            shared[id(key)] = len(accessors) - 1
        return len(accessors) - 1

    everything = np.concatenate([np.asarray(p[1], dtype=np.float64).reshape(-1, 3) for p in parts]) if parts else np.zeros((0, 3))
    origin = (everything.min(axis=0) + everything.max(axis=0)) / 2.0 if far_from_origin(everything) else None
    meshes, nodes = [], []
    for name, vertices, faces, rgba in parts:
        pos = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        pos = (pos if origin is None else pos - origin).astype("<f4")
        primitive: dict = {"attributes": {
            "POSITION": add(pos, {"componentType": 5126, "type": "VEC3", "count": len(pos),
                                  "min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()}),
            "COLOR_0": add(np.asarray(rgba, dtype=np.uint8).reshape(-1, 4),
                           {"componentType": 5121, "normalized": True, "type": "VEC4", "count": len(pos)}, key=rgba),
        }}
        if faces is None:
            primitive["mode"] = 0  # POINTS
        else:
            idx = np.asarray(faces, dtype="<u4").reshape(-1)
            primitive["indices"] = add(idx, {"componentType": 5125, "type": "SCALAR", "count": len(idx),
                                             "min": [int(idx.min())] if len(idx) else [0],
                                             "max": [int(idx.max())] if len(idx) else [0]}, key=faces)
            primitive["mode"] = 4  # TRIANGLES
        meshes.append({"name": name, "primitives": [primitive]})
        nodes.append({"name": name, "mesh": len(meshes) - 1,
                      **({} if origin is None else {"translation": origin.tolist()})})
    doc = {
        "asset": {"version": "2.0", "generator": "regiongrasp"},
        "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes, "meshes": meshes, "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": offset}],
    }
    import json
    import struct

    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * ((-len(text)) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(text), 0x4E4F534A) + text
            + struct.pack("<II", len(binary), 0x004E4942) + binary)
