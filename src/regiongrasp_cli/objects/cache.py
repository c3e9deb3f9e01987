"""Per-object geometry cache: closed mesh, surface sample, signed-distance grid, convex parts.

Layout: `resources.cache_dir()/objects/<key>/` where key is the sha256 of the input mesh
content (vertex and face bytes) and of the build settings, holding

- `geometry.safetensors`: mesh_vertices (V, 3) f64, mesh_faces (F, 3) i64 (the closed solid);
  points / normals (N, 3) f32 and face_ids (N,) i64 (N = 2048 surface sample); sdf_values
  (X, Y, Z) f16, sdf_origin (3,) f64 (spacing in the metadata); convex_vertices (sum V_p, 3)
  f64, convex_faces (sum F_p, 3) i64 (per-part indices), convex_vertex_counts and
  convex_face_counts (P,) i64;
- `mesh.obj` (the closed solid) and `convex.obj` (one `o` group per part, for pybullet);
- `info.json`: what was repaired, sizes, settings.

Builders write into a fresh temporary folder next to the final one and rename it into place
(atomic on one filesystem); when two processes build the same key, the second rename fails,
and that builder discards its copy and uses the winner's. The build is deterministic, so a
rebuild gives byte-identical files.
"""

from __future__ import annotations

import gc
import hashlib
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from typing import TYPE_CHECKING

import numpy as np

from regiongrasp_cli.errors import RegionGraspError
from regiongrasp_cli.outputs import FolderTaken, atomic_folder

if TYPE_CHECKING:  # imported where used: finding a built cache folder needs no trimesh (~0.3 s)
    import trimesh

FORMAT_VERSION = 2  # 2: the sample's normals over a point spacing (`points.sample.surface_normals`)
NUM_POINTS = 2048
SDF_SPACING = 0.002
MAX_HULL_VERTICES = 64
FILES = ("geometry.safetensors", "mesh.obj", "convex.obj", "info.json")


@dataclass(frozen=True, eq=False)
class ObjectGeometry:
    """Everything cached for one object. points / normals : (N, 3) float32; face_ids : (N,)
    indices into mesh.faces; sdf : the signed-distance grid; convex : closed hulls."""

    key: str
    folder: Path
    mesh: trimesh.Trimesh
    points: np.ndarray
    normals: np.ndarray
    face_ids: np.ndarray
    sdf: "SDFGrid"  # noqa: F821
    convex: tuple[trimesh.Trimesh, ...]
    info: dict


def objects_cache_dir() -> Path:
    from regiongrasp_cli.resources import cache_dir

    return cache_dir() / "objects"


def _settings() -> dict:
    return {"format": FORMAT_VERSION, "num_points": NUM_POINTS, "sample_seed": 0,
            "sdf_spacing_m": SDF_SPACING, "max_hull_vertices": MAX_HULL_VERTICES}


def mesh_key(mesh: trimesh.Trimesh) -> str:
    """sha256 of the mesh content (float64 vertices, int64 faces, little-endian) and settings."""
    return mesh_key_arrays(mesh.vertices, mesh.faces)


def mesh_key_arrays(vertices: np.ndarray, faces: np.ndarray) -> str:
    """`mesh_key` of the mesh (vertices (V, 3), faces (F, 3)) without building a Trimesh."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(faces, dtype="<i8").tobytes())
    h.update(json.dumps(_settings(), sort_keys=True).encode())
    return h.hexdigest()


def _convex_obj_text(parts: list[trimesh.Trimesh]) -> str:
    lines, offset = [], 1
    for i, part in enumerate(parts):
        lines.append(f"o part_{i:03d}")
        lines += [f"v {x:.8f} {y:.8f} {z:.8f}" for x, y, z in part.vertices]
        lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in part.faces]
        offset += len(part.vertices)
    return "\n".join(lines) + "\n"


def _solid_parts(solid: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    """The cache's convex parts of a closed solid (V-HACD, hulls of at most 64 vertices)."""
    from regiongrasp_cli.objects.convex import convex_parts

    return convex_parts(solid, max_hull_vertices=MAX_HULL_VERTICES)


def _split_parts(t: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices, faces) of each convex part in a geometry.safetensors' arrays."""
    parts, v0, f0 = [], 0, 0
    for nv, nf in zip(t["convex_vertex_counts"].tolist(), t["convex_face_counts"].tolist()):
        parts.append((t["convex_vertices"][v0:v0 + nv], t["convex_faces"][f0:f0 + nf]))
        v0, f0 = v0 + nv, f0 + nf
    return parts


def convex_parts_of(mesh: trimesh.Trimesh, what: str = "mesh") -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices, faces) of the convex parts the cache holds for `mesh`, read from its folder
    when that is built; else made exactly as a build makes them (the repaired solid's V-HACD
    parts) without the rest of the build (sample, signed-distance grid), for callers that need
    only the parts: on a 2-million-face mesh the grid is 19 of a build's 32 s."""
    from regiongrasp_cli.objects.repair import make_solid

    final = objects_cache_dir() / mesh_key(mesh)
    if all((final / f).is_file() for f in FILES):
        try:
            from safetensors.numpy import load_file  # numpy only: metrics' workers skip torch

            return _split_parts(load_file(str(final / "geometry.safetensors")))
        except Exception:  # a damaged folder: the parts are made below, the folder left to `geometry`
            pass
    import trimesh

    # on a copy, whose caches (the repair's adjacency and edges: 470 MB for 2 million faces)
    # die with it here: trimesh's caches form reference cycles, which array allocations never
    # trigger a collection of, so they would otherwise outlive this call into the metrics'
    # distance-tree build
    copy = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=False)
    parts = [(np.asarray(p.vertices), np.asarray(p.faces)) for p in _solid_parts(make_solid(copy, what).mesh)]
    del copy
    gc.collect()
    return parts


def _build_into(folder: Path, mesh: trimesh.Trimesh, what: str, key: str) -> None:
    from safetensors.numpy import save_file

    from regiongrasp_cli.mesh.obj import obj_text
    from regiongrasp_cli.objects.repair import make_solid
    from regiongrasp_cli.objects.sdf import build_sdf_values
    from regiongrasp_cli.points.sample import sample_surface

    repaired = make_solid(mesh, what)
    solid = repaired.mesh
    sample = sample_surface(solid, NUM_POINTS, seed=0)
    values, origin, spacing = build_sdf_values(solid, spacing=SDF_SPACING)
    parts = _solid_parts(solid)
    tensors = {
        "mesh_vertices": np.ascontiguousarray(solid.vertices, dtype=np.float64),
        "mesh_faces": np.ascontiguousarray(solid.faces, dtype=np.int64),
        "points": np.ascontiguousarray(sample.points, dtype=np.float32),
        "normals": np.ascontiguousarray(sample.normals, dtype=np.float32),
        "face_ids": np.ascontiguousarray(sample.face_ids, dtype=np.int64),
        "sdf_values": np.ascontiguousarray(values, dtype=np.float16),
        "sdf_origin": np.ascontiguousarray(origin, dtype=np.float64),
        "convex_vertices": np.ascontiguousarray(np.concatenate([p.vertices for p in parts]), dtype=np.float64),
        "convex_faces": np.ascontiguousarray(np.concatenate([p.faces for p in parts]), dtype=np.int64),
        "convex_vertex_counts": np.array([len(p.vertices) for p in parts], dtype=np.int64),
        "convex_face_counts": np.array([len(p.faces) for p in parts], dtype=np.int64),
    }
    save_file(tensors, str(folder / "geometry.safetensors"),
              metadata={"regiongrasp": json.dumps({"format": FORMAT_VERSION, "sdf_spacing": float(spacing), "key": key})})
    # (one metadata entry: safetensors writes several in no fixed order, which would break identical rebuilds)
    (folder / "mesh.obj").write_text(obj_text(solid.vertices, solid.faces, "solid"))
    (folder / "convex.obj").write_text(_convex_obj_text(parts))
    info = {
        "key": key, "settings": _settings(), "repair": list(repaired.steps),
        "mesh": {"vertices": len(solid.vertices), "faces": len(solid.faces), "bodies": int(solid.body_count),
                 "volume_m3": round(float(solid.volume), 12), "extents_m": [round(float(e), 7) for e in solid.extents]},
        "sdf": {"shape": list(values.shape), "spacing_m": float(spacing)},
        "convex": {"parts": len(parts), "max_vertices": int(max(len(p.vertices) for p in parts))},
    }
    (folder / "info.json").write_text(json.dumps(info, indent=1) + "\n")


def ensure_geometry(mesh: trimesh.Trimesh, what: str = "mesh") -> Path:
    """The cache folder for `mesh`, building it first if needed (safe with concurrent builders)."""
    key = mesh_key(mesh)
    root = objects_cache_dir()
    final = root / key
    if all((final / f).is_file() for f in FILES):
        return final
    root.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_folder(final, prefix=f".build-{key[:16]}-") as tmp:
            _build_into(tmp, mesh, what, key)
            if final.exists() and not all((final / f).is_file() for f in FILES):
                shutil.rmtree(final, ignore_errors=True)  # a broken leftover (no builder makes one)
    except FolderTaken:
        pass  # a concurrent builder published first: use theirs
    if not all((final / f).is_file() for f in FILES):
        raise RegionGraspError(f"could not write the object cache at {final}")
    return final


def read_geometry(folder: Path) -> ObjectGeometry:
    """Load a built cache folder."""
    import torch
    import trimesh
    from safetensors import safe_open
    from safetensors.numpy import load_file

    from regiongrasp_cli.objects.sdf import SDFGrid

    path = folder / "geometry.safetensors"
    t = load_file(str(path))
    with safe_open(str(path), framework="numpy") as fh:
        meta = fh.metadata() or {}
    mesh = trimesh.Trimesh(t["mesh_vertices"], t["mesh_faces"], process=False)
    parts = [trimesh.Trimesh(v, f, process=False) for v, f in _split_parts(t)]
    sdf = SDFGrid(torch.from_numpy(t["sdf_values"].astype(np.float32)), torch.from_numpy(t["sdf_origin"].astype(np.float32)),
                  float(json.loads(meta["regiongrasp"])["sdf_spacing"]))
    info = json.loads((folder / "info.json").read_text())
    return ObjectGeometry(folder.name, folder, mesh, t["points"], t["normals"], t["face_ids"], sdf, tuple(parts), info)


def geometry(mesh: trimesh.Trimesh, what: str = "mesh") -> ObjectGeometry:
    """Cached geometry of any mesh in metres (built on first use; a damaged or tampered cache
    folder, e.g. a geometry.safetensors that is not one, is removed and rebuilt once)."""
    folder = ensure_geometry(mesh, what)
    try:
        return read_geometry(folder)
    except Exception:  # safetensors/json errors of a damaged folder
        shutil.rmtree(folder, ignore_errors=True)
    return read_geometry(ensure_geometry(mesh, what))


def object_geometry(object_id: str) -> ObjectGeometry:
    """Cached geometry of a library object by id (e.g. 'mug-0042')."""
    from regiongrasp_cli.objects.library import load_mesh

    return geometry(load_mesh(object_id), object_id)


def build_objects(object_ids: Iterable[str], progress: Callable[[str], None] | None = None) -> list[Path]:
    """Build (or find) the cache of each id in turn; `progress(id)` after each."""
    from regiongrasp_cli.objects.library import load_mesh

    out = []
    for oid in object_ids:
        out.append(ensure_geometry(load_mesh(oid), oid))
        if progress is not None:
            progress(oid)
    return out
