"""Load an object mesh (or point cloud) from disk into metres, refusing what cannot be used.

- Formats: OBJ, PLY, STL, OFF, GLB/GLTF (trimesh; a plain triangle OBJ and a binary STL are
  read by numpy alone, `mesh.obj` and `mesh.stl`, with the same result and without trimesh's
  start-up). OBJ files are decoded and their relative indices resolved first (`mesh.obj`).
- Only regular files are read (a FIFO would block), within MAX_FILE_BYTES, MAX_VERTICES and
  MAX_FACES, counted before the geometry is built where the format allows. A scene of
  several geometries is merged with each node's transform applied. A PLY with vertices but
  no faces is a point cloud.
- Vertex order of the file is kept (no merging), so `--point-index` means what a viewer shows;
  an STL, which has no vertex list, has its equal corners welded into vertices numbered by
  first appearance (`mesh.stl.weld_corners`).
- Winding: faces wound inward, or against their neighbours, are turned outward
  (`geometry.orient`; vertices and face order unchanged), with a warning saying how many.
- Units: the file's coordinates times `UNIT_SCALE[units]` are metres. Implausible sizes for a
  hand-held object warn with the likely unit mistake.
- Arrays (`mesh_from_arrays`, the Python API's input) pass the same checks as a file's geometry.
"""

from __future__ import annotations

import hashlib
import io
import warnings
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError, RegionGraspWarning
from regiongrasp_cli.inputs import regular_file_size
from regiongrasp_cli.mesh.obj import parse_plain_obj, read_obj_text, resolve_relative_indices
from regiongrasp_cli.mesh.stl import binary_stl_face_count, read_binary_stl, weld_corners

SUPPORTED_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}
# Bounding-box diagonal of a plausible one-hand object, metres.
PLAUSIBLE_DIAGONAL_M = (0.02, 0.60)
# What a mesh may hold. 2 M faces run within 30 s and 2 GB (tests/benchmarks/bench_bounds.py);
# a triangle soup (an STL before welding, an OBJ without shared corners) has 3 vertices a face.
MAX_FILE_BYTES = 600 * 2**20
MAX_FACES = 2_500_000
MAX_VERTICES = 3 * MAX_FACES


@dataclass(frozen=True, eq=False)
class LoadedMesh:
    """An object as read from disk.

    vertices : (V, 3) float64, in the file's own units and frame
    faces    : (F, 3) int64, or None for a point cloud
    units    : "m", "cm" or "mm"; `scale` converts file units to metres
    """

    path: Path
    sha256: str
    vertices: np.ndarray
    faces: np.ndarray | None
    units: str
    scale: float

    @property
    def is_point_cloud(self) -> bool:
        return self.faces is None

    @property
    def vertices_m(self) -> np.ndarray:
        """(V, 3) vertices in metres, in the file's frame."""
        return self.vertices * self.scale

    @cached_property
    def trimesh(self):
        """The surface in metres as a `trimesh.Trimesh` (raises for a point cloud)."""
        import trimesh

        self.require_surface("this step")
        return trimesh.Trimesh(self.vertices_m, self.faces, process=False, validate=False)

    def require_surface(self, what: str) -> None:
        """Refuse a point cloud where a surface is needed (metrics, simulation)."""
        if self.faces is None:
            raise InputError(f"{self.path.name} is a point cloud (no faces): {what} needs a surface mesh")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _read_geometry(path: Path, obj_text: str | None):
    import trimesh

    kwargs = {"process": False}
    source = str(path)
    if obj_text is not None:
        kwargs.update(file_type="obj", maintain_order=True, skip_materials=True, group_material=False)
        source = io.BytesIO(obj_text.encode("utf-8"))
    try:
        loaded = trimesh.load(source, **kwargs)
    except Exception as exc:  # trimesh raises many kinds for broken files
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"cannot read {path.name}: {reason[:200]}") from exc
    if isinstance(loaded, trimesh.Scene):
        parts = []
        for name in loaded.graph.nodes_geometry:
            transform, geometry_name = loaded.graph[name]
            geometry = loaded.geometry[geometry_name]
            if isinstance(geometry, (trimesh.Trimesh, trimesh.PointCloud)):
                parts.append(geometry.copy().apply_transform(transform))
        return parts
    return [loaded]


def _merge(parts, path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    import trimesh

    meshes = [p for p in parts if isinstance(p, trimesh.Trimesh) and len(p.faces)]
    clouds = [p for p in parts if isinstance(p, trimesh.PointCloud) or (isinstance(p, trimesh.Trimesh) and not len(p.faces))]
    if meshes:
        vertices, faces, offset = [], [], 0
        for m in meshes:
            vertices.append(np.asarray(m.vertices, dtype=np.float64))
            faces.append(np.asarray(m.faces, dtype=np.int64) + offset)
            offset += len(m.vertices)
        return np.concatenate(vertices), np.concatenate(faces)
    if clouds:
        return np.concatenate([np.asarray(c.vertices, dtype=np.float64) for c in clouds]), None
    raise InputError(f"{path.name} contains no geometry")


def _check_counts(path: Path, vertices: int, faces: int) -> None:
    if vertices > MAX_VERTICES:
        raise InputError(f"{path.name} has {vertices} vertices; the limit is {MAX_VERTICES}")
    if faces > MAX_FACES:
        raise InputError(f"{path.name} has {faces} faces; the limit is {MAX_FACES} (simplify the mesh first)")


def _read_obj(path: Path) -> tuple[tuple[np.ndarray, np.ndarray] | None, str]:
    """(plain arrays or None, decoded text with absolute indices) of an OBJ, counts checked first."""
    text = read_obj_text(path)
    vertices = text.count("\nv ") + text.startswith("v ")
    faces = text.count("\nf ") + text.startswith("f ")
    _check_counts(path, vertices, faces)
    text = resolve_relative_indices(text)
    return parse_plain_obj(text), text


def _check(vertices: np.ndarray, faces: np.ndarray | None, path: Path) -> np.ndarray | None:
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        if faces is None:
            raise InputError(f"{path.name} is empty: no vertices")
        raise InputError(f"{path.name} has faces but no vertices")
    if not np.isfinite(vertices).all():
        bad = int((~np.isfinite(vertices)).any(axis=1).sum())
        raise InputError(f"{path.name} has {bad} vertices with NaN or infinite coordinates")
    if faces is None:
        if len(vertices) < MIN_CLOUD_POINTS:
            raise InputError(f"{path.name} is a point cloud of only {len(vertices)} points")
        return None
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(f"{path.name} has faces that are not triangles")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise InputError(f"{path.name} has faces that index missing vertices")
    tri = vertices[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    extent = float(np.ptp(vertices, axis=0).max())
    if not (area2 > (extent * 1e-9) ** 2).any():
        raise InputError(f"{path.name} has only degenerate (zero-area) faces")
    return faces


MIN_CLOUD_POINTS = 32


def distinct_cloud(vertices: np.ndarray, path: Path) -> np.ndarray:
    """A point cloud's points with exact repeats dropped (first occurrences, in order): a
    repeated point adds nothing, and a cloud of many copies of a few points stalls the
    neighbour searches (a million copies of one point hung the normal estimate for minutes).
    InputError when fewer than MIN_CLOUD_POINTS distinct points remain."""
    _, first = np.unique(vertices, axis=0, return_index=True)
    if len(first) < MIN_CLOUD_POINTS:
        raise InputError(f"{path.name} is a point cloud of only {len(first)} distinct points "
                         f"({len(vertices)} given); at least {MIN_CLOUD_POINTS} are needed")
    return vertices if len(first) == len(vertices) else vertices[np.sort(first)]


def _outward(vertices: np.ndarray, faces: np.ndarray | None, name: str) -> np.ndarray | None:
    """The faces wound outward (`geometry.orient.orient_outward`), warning when any were not."""
    if faces is None:
        return None
    from regiongrasp_cli.geometry.orient import orient_outward

    faces, flipped = orient_outward(vertices, faces)
    if flipped:
        warnings.warn(f"{name}: {flipped} of {len(faces)} faces were wound inward or against their neighbours; "
                      "they are turned outward", RegionGraspWarning, stacklevel=3)
    return faces


def _warn_units(vertices_m: np.ndarray, units: str, name: str) -> None:
    diagonal = float(np.linalg.norm(np.ptp(vertices_m, axis=0)))
    low, high = PLAUSIBLE_DIAGONAL_M
    if low <= diagonal <= high:
        return
    base = vertices_m / UNIT_SCALE[units]
    hints = [
        u for u, s in UNIT_SCALE.items()
        if u != units and low <= np.linalg.norm(np.ptp(base * s, axis=0)) <= high
    ]
    hint = f"; if the file is in {hints[0]}, pass --units {hints[0]}" if hints else ""
    size = "large" if diagonal > high else "small"
    warnings.warn(
        f"{name} is {diagonal:.4g} m across (bounding-box diagonal), too {size} for a hand-held "
        f"object read as --units {units}{hint}",
        RegionGraspWarning,
        stacklevel=3,
    )


def load_mesh(path: str | Path, units: str = "m") -> LoadedMesh:
    """Read a mesh or point cloud file and check it.

    Raises InputError with a one-line reason for a missing, unreadable, empty or broken file.
    """
    path = Path(path)
    if units not in UNIT_SCALE:
        raise InputError(f"--units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    size = regular_file_size(path, "mesh")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise InputError(
            f"unsupported mesh format {path.suffix or '(no extension)'!r} for {path.name}; "
            f"use one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if size == 0:
        raise InputError(f"{path.name} is an empty file")
    if size > MAX_FILE_BYTES:
        raise InputError(f"{path.name} is {size / 2**20:.0f} MiB; the limit is {MAX_FILE_BYTES // 2**20} MiB")
    try:
        sha = _sha256(path)
        plain, obj_text = _read_obj(path) if path.suffix.lower() == ".obj" else (None, None)
        stl_faces = binary_stl_face_count(path, size) if path.suffix.lower() == ".stl" else None
        if stl_faces is not None:
            _check_counts(path, 3 * stl_faces, stl_faces)
            plain = read_binary_stl(path, stl_faces)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from exc
    vertices, faces = plain if plain is not None else _merge(_read_geometry(path, obj_text), path)
    if path.suffix.lower() == ".stl" and plain is None and faces is not None:
        vertices, faces = weld_corners(vertices[faces].reshape(-1, 3))  # an ASCII STL, as trimesh read it
    _check_counts(path, len(vertices), 0 if faces is None else len(faces))
    faces = _outward(vertices, _check(vertices, faces, path), path.name)
    if faces is None:
        vertices = distinct_cloud(vertices, path)
    scale = UNIT_SCALE[units]
    _warn_units(vertices * scale, units, path.name)
    return LoadedMesh(path=path, sha256=sha, vertices=vertices, faces=faces, units=units, scale=scale)


def mesh_from_arrays(vertices, faces=None, units: str = "m", name: str = "mesh arrays") -> LoadedMesh:
    """An object from arrays, checked as a file's geometry is (`name` stands for the file name
    in messages and in grasps.json).

    vertices : (V, 3) numbers, in `units`;  faces : (F, 3) integer vertex indices, or None for
    a point cloud. Raises InputError with a one-line reason for wrong shapes or types, NaN or
    infinite coordinates, indices out of range, or only degenerate faces."""
    if units not in UNIT_SCALE:
        raise InputError(f"units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    path = Path(name)
    try:
        v = np.array(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"vertices must be a (V, 3) array of numbers, got {type(vertices).__name__}") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise InputError(f"vertices must be a (V, 3) array, got shape {v.shape}")
    f = None
    if faces is not None:
        f = np.asarray(faces)
        if f.ndim != 2 or f.shape[1] != 3:
            raise InputError(f"faces must be an (F, 3) array of vertex indices (or None for a point cloud), got shape {f.shape}")
        if len(f) == 0:
            raise InputError("faces is empty; pass faces=None for a point cloud")
        if not np.issubdtype(f.dtype, np.integer):
            raise InputError(f"faces must be integer vertex indices, got dtype {f.dtype}")
        f = f.astype(np.int64)
    _check_counts(path, len(v), 0 if f is None else len(f))
    f = _outward(v, _check(v, f, path), path.name)
    if f is None:
        v = distinct_cloud(v, path)
    scale = UNIT_SCALE[units]
    _warn_units(v * scale, units, path.name)
    digest = hashlib.sha256(np.ascontiguousarray(v).tobytes())
    if f is not None:
        digest.update(np.ascontiguousarray(f).tobytes())
    return LoadedMesh(path=path, sha256=digest.hexdigest(), vertices=v, faces=f, units=units, scale=scale)
