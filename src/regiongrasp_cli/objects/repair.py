"""Make a mesh a closed solid (watertight, consistently wound, one body, volume > 0), or refuse.

Steps, each tried only when the previous did not suffice:

1. clean: merge vertices by position (texture seams), drop degenerate and duplicate faces,
   fix winding and normals;
2. if it is watertight but made of several overlapping bodies: boolean union (manifold3d);
3. fill small holes;
4. remesh: signed distance with a winding-number sign on a grid, meshed by marching
   tetrahedra (closed by construction; it rounds details smaller than the grid step).

The result keeps the largest body when pieces do not touch. A mesh with no volume at all
(a flat sheet, a point cloud) is refused with InputError naming the problem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.geometry.distance import signed_distance


@dataclass(frozen=True)
class Repaired:
    """mesh : the closed solid; steps : what was done to it, in order (empty: nothing)."""

    mesh: trimesh.Trimesh
    steps: tuple[str, ...]


def is_solid(mesh: trimesh.Trimesh) -> bool:
    return bool(mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0)


def _clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices=np.asarray(mesh.vertices, dtype=np.float64), faces=np.asarray(mesh.faces), process=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    trimesh.repair.fix_normals(mesh, multibody=True)
    return mesh


def _union_bodies(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    bodies = mesh.split(only_watertight=False)
    if len(bodies) < 2 or not all(is_solid(b) for b in bodies):
        return None
    try:
        out = trimesh.boolean.union(list(bodies), engine="manifold")
    except Exception:  # manifold refuses some inputs; the caller then tries the next repair
        return None
    return out if is_solid(out) else None


def _largest_body(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    bodies = mesh.split(only_watertight=True)
    if len(bodies) <= 1:
        return mesh
    return max(bodies, key=lambda b: b.volume)


def remesh(mesh: trimesh.Trimesh, step: float) -> trimesh.Trimesh:
    """Closed surface of the winding-number inside of `mesh`, meshed at about `step` metres.

    Signed distance (winding-number sign) on a regular grid, then manifold3d's marching
    tetrahedra over its trilinear interpolation: manifold by construction, unlike plain
    marching cubes, whose ambiguous cells can leave edges shared by four faces.
    """
    import manifold3d

    lo, hi = mesh.bounds
    lo, hi = lo - 2 * step, hi + 2 * step
    counts = np.maximum(np.ceil((hi - lo) / step).astype(int) + 1, 2)
    axes = [lo[i] + step * np.arange(counts[i]) for i in range(3)]
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    grid = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    sdf = signed_distance(grid, mesh.vertices, mesh.faces, "winding")
    values = (-sdf).tolist()  # manifold3d wants positive inside; x slowest, z fastest
    nx, ny, nz = (int(c) for c in counts)
    x0, y0, z0 = (float(v) for v in lo)
    inv = 1.0 / step
    syz, sz = ny * nz, nz

    def field(x: float, y: float, z: float) -> float:
        fx, fy, fz = (x - x0) * inv, (y - y0) * inv, (z - z0) * inv
        i, j, k = min(max(int(fx), 0), nx - 2), min(max(int(fy), 0), ny - 2), min(max(int(fz), 0), nz - 2)
        tx, ty, tz = min(max(fx - i, 0.0), 1.0), min(max(fy - j, 0.0), 1.0), min(max(fz - k, 0.0), 1.0)
        b = i * syz + j * sz + k
        c00 = values[b] * (1 - tz) + values[b + 1] * tz
        c01 = values[b + sz] * (1 - tz) + values[b + sz + 1] * tz
        c10 = values[b + syz] * (1 - tz) + values[b + syz + 1] * tz
        c11 = values[b + syz + sz] * (1 - tz) + values[b + syz + sz + 1] * tz
        return (c00 * (1 - ty) + c01 * ty) * (1 - tx) + (c10 * (1 - ty) + c11 * ty) * tx

    bounds = [x0 + step, y0 + step, z0 + step, float(hi[0]) - step, float(hi[1]) - step, float(hi[2]) - step]
    solid = manifold3d.Manifold.level_set(field, bounds, step, 0.0)
    solid = solid.simplify(0.2 * step)  # merge the many sliver triangles, within a fifth of a step
    out = solid.to_mesh()
    # process=False: trimesh's vertex merging would fuse close vertices and break manifoldness
    return trimesh.Trimesh(np.asarray(out.vert_properties[:, :3], dtype=np.float64), np.asarray(out.tri_verts, dtype=np.int64), process=False)


def make_solid(mesh: trimesh.Trimesh, what: str = "mesh", remesh_step: float | None = None) -> Repaired:
    """Return `mesh` as a closed solid (see module docstring) with the steps taken.

    remesh_step : grid step in metres for the last resort; default 1/100 of the largest side.
    """
    if len(mesh.faces) == 0:
        raise InputError(f"{what} has no faces (a point cloud cannot be made a solid)")
    if is_solid(mesh) and mesh.body_count == 1:
        return Repaired(mesh, ())
    steps: list[str] = []
    cleaned = _clean(mesh)
    steps.append("cleaned (merged vertices, dropped degenerate faces, fixed winding)")
    if is_solid(cleaned) and cleaned.body_count == 1:
        return Repaired(cleaned, tuple(steps))
    if cleaned.is_watertight:
        union = _union_bodies(cleaned)
        if union is not None:
            steps.append(f"merged overlapping bodies by boolean union ({union.body_count} separate after)")
            return Repaired(union, tuple(steps))
    else:
        filled = cleaned.copy()
        trimesh.repair.fill_holes(filled)
        if is_solid(filled) and filled.body_count == 1:
            steps.append("filled holes")
            return Repaired(filled, tuple(steps))
    extent = float(cleaned.extents.max())
    if extent <= 0 or cleaned.area <= 0:
        raise InputError(f"{what} is degenerate (zero size or area)")
    step = remesh_step or float(np.clip(extent / 80.0, 0.0005, 0.003))
    solid = remesh(cleaned, step)
    if len(solid.faces) == 0 or solid.volume <= 1e-12:
        raise InputError(f"{what} encloses no volume (open sheet?), cannot make it a solid")
    solid = _largest_body(solid)
    if not is_solid(solid):
        raise InputError(f"{what} could not be made watertight (remeshing at {step * 1000:.1f} mm failed)")
    steps.append(f"remeshed (winding-number signed distance, marching tetrahedra) at {step * 1000:.2f} mm")
    return Repaired(solid, tuple(steps))
