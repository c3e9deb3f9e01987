"""Watertight building blocks for procedural objects: profiles, revolves, hulls, booleans.

Every helper returns a closed, consistently wound `trimesh.Trimesh` in metres. Conventions:

- z is up; solids of revolution turn around the z axis.
- A profile is a polyline of (r, z) points that starts and ends on the axis (r = 0), going
  out along the bottom, up the outside and back in over the top (counter-clockwise in the
  (r, z) plane), so that `revolve` closes it into a solid.
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh import creation


def fillet(points: np.ndarray, radii: np.ndarray | list[float], steps: int = 4) -> np.ndarray:
    """Round the corners of a polyline with quadratic arcs.

    points : (P, 2) float polyline; radii : (P,) fillet radius at each vertex (0 keeps the
    corner; the two end points are always kept). Returns a (P', 2) polyline with the same
    end points. The cut-back at a corner is capped at 45% of each adjacent edge.
    """
    points = np.asarray(points, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    out = [points[0]]
    for i in range(1, len(points) - 1):
        p, a, b, r = points[i], points[i - 1], points[i + 1], radii[i]
        la, lb = np.linalg.norm(a - p), np.linalg.norm(b - p)
        if r <= 0 or la == 0 or lb == 0:
            out.append(p)
            continue
        u1, u2 = (a - p) / la, (b - p) / lb
        cos = float(np.clip(u1 @ u2, -1.0, 1.0))
        theta = np.arccos(cos)
        if theta > np.pi - 1e-3:  # straight line: nothing to round
            out.append(p)
            continue
        d = min(r / np.tan(theta / 2.0), 0.45 * la, 0.45 * lb)
        p1, p2 = p + u1 * d, p + u2 * d
        t = np.linspace(0.0, 1.0, steps + 1)[:, None]
        out.extend((1 - t) ** 2 * p1 + 2 * t * (1 - t) * p + t**2 * p2)
    out.append(points[-1])
    return np.asarray(out)


def profile(rows: list[tuple[float, float, float]], steps: int = 3, spacing: float = 2e-4) -> np.ndarray:
    """(r, z, fillet) rows -> filleted profile without points closer than `spacing` (trimesh's
    revolve leaves holes at sub-0.1 mm steps)."""
    arr = np.asarray(rows, dtype=np.float64)
    pts = fillet(arr[:, :2], arr[:, 2], steps=steps)
    keep = [0]
    for i in range(1, len(pts) - 1):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) >= spacing:
            keep.append(i)
    if np.linalg.norm(pts[-1] - pts[keep[-1]]) < spacing and len(keep) > 1:
        keep.pop()
    return pts[keep + [len(pts) - 1]]


def revolve(profile: np.ndarray, sections: int = 48) -> trimesh.Trimesh:
    """Solid of revolution of an (r, z) profile that starts and ends on the axis, or of a closed
    loop off the axis (first point repeated last) for a hollow tube."""
    profile = np.asarray(profile, dtype=np.float64).copy()
    closed_loop = np.allclose(profile[0], profile[-1]) and profile[:, 0].min() > 0
    if not closed_loop:
        if abs(profile[0, 0]) > 1e-12 or abs(profile[-1, 0]) > 1e-12:
            raise ValueError("a revolve profile must start and end on the axis (r = 0) or be a closed loop")
        profile[0, 0] = profile[-1, 0] = 0.0
    # drop repeated points, they would make zero-area faces
    keep = np.ones(len(profile), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(profile, axis=0), axis=1) > 2e-5  # 20 um: finer steps are fillet noise
    if not keep[-1]:  # keep the closing point (on the axis); drop its near twin instead
        keep[-1], keep[-2] = True, False
    mesh = creation.revolve(profile[keep], sections=sections)
    return _oriented(mesh)


def hull(points: np.ndarray) -> trimesh.Trimesh:
    """Convex hull of a point cloud as a closed mesh."""
    return _oriented(trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64)))


def sphere_points(center, radius: float, subdivisions: int = 1) -> np.ndarray:
    """(P, 3) points on a small icosphere, for building rounded hulls."""
    return creation.icosphere(subdivisions=subdivisions, radius=radius).vertices + np.asarray(center)


def rounded_box(extents, radius: float, subdivisions: int = 2) -> trimesh.Trimesh:
    """Box of `extents` (3,) centred on the origin with edges rounded by `radius` (0: sharp)."""
    extents = np.asarray(extents, dtype=np.float64)
    radius = float(min(radius, 0.49 * extents.min()))
    if radius <= 1e-5:
        return _oriented(creation.box(extents=extents))
    half = extents / 2.0 - radius
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    pts = np.concatenate([sphere_points(c, radius, subdivisions) for c in corners])
    return hull(pts)


def chamfered_box(extents, chamfer: float) -> trimesh.Trimesh:
    """Box of `extents` (3,) centred on the origin with 45-degree chamfers of size `chamfer`."""
    extents = np.asarray(extents, dtype=np.float64)
    c = float(min(chamfer, 0.45 * extents.min()))
    h = extents / 2.0
    pts = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                s = np.array([sx, sy, sz])
                for axis in range(3):
                    p = h * s
                    p[axis] -= s[axis] * c
                    pts.append(p)
    return hull(np.array(pts))


def rounded_slab(width: float, length: float, thickness: float, corner: float, edge: float,
                 sections: int = 8) -> trimesh.Trimesh:
    """Flat slab (x width, y length, z thickness) with rounded plan corners and rounded edges.

    corner : plan-view corner radius; edge : radius rounding the top and bottom edges.
    """
    edge = float(min(edge, 0.49 * thickness))
    corner = float(max(min(corner, 0.49 * min(width, length)), edge + 1e-4))
    ring = []
    cx, cy = width / 2 - corner, length / 2 - corner
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        start = k * np.pi / 2
        for a in np.linspace(start, start + np.pi / 2, sections):
            ring.append((sx * cx + corner * np.cos(a), sy * cy + corner * np.sin(a)))
    ring = np.array(ring)
    pts = []
    # offset rings: the plan outline shrunk by (edge - edge*cos) at heights around each edge
    for phi in np.linspace(0, np.pi / 2, 5):
        inset = edge * (1 - np.cos(phi))
        scale_x = (width / 2 - inset) / (width / 2)
        scale_y = (length / 2 - inset) / (length / 2)
        z = thickness / 2 - edge + edge * np.sin(phi)
        for zz in (z, -z):
            pts.append(np.column_stack([ring[:, 0] * scale_x, ring[:, 1] * scale_y, np.full(len(ring), zz)]))
    return hull(np.concatenate(pts))


def sweep(path: np.ndarray, rings: np.ndarray) -> trimesh.Trimesh:
    """Closed solid around a centreline in the x-y plane (a banana, a claw, a bent handle).

    path : (P, 3) stations with z = 0, P >= 3, no sharp turns; rings : (P - 2, K, 2) the
    cross-section at each inner station as (in-plane normal, z) offsets going once around the
    centreline; the first and last stations are the solid's two tips (single vertices).
    """
    path = np.asarray(path, dtype=np.float64)
    rings = np.asarray(rings, dtype=np.float64)
    P, K = len(path), rings.shape[1]
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    up = np.array([0.0, 0.0, 1.0])
    normal = np.cross(up, tangent)
    inner = path[1:-1, None, :] + rings[..., :1] * normal[1:-1, None, :] + rings[..., 1:2] * up
    verts = np.concatenate([path[:1], inner.reshape(-1, 3), path[-1:]])
    k = np.arange(K)
    k1 = (k + 1) % K
    faces = [np.column_stack([np.zeros(K, int), 1 + k1, 1 + k])]
    for i in range(P - 3):
        a, b = 1 + i * K, 1 + (i + 1) * K
        faces += [np.column_stack([a + k, a + k1, b + k1]), np.column_stack([a + k, b + k1, b + k])]
    last, tip = 1 + (P - 3) * K, len(verts) - 1
    faces.append(np.column_stack([last + k, last + k1, np.full(K, tip)]))
    return _oriented(trimesh.Trimesh(verts, np.concatenate(faces), process=True))


def ellipse_rings(radii_n: np.ndarray, radii_z: np.ndarray, sides: int, power: float = 2.0) -> np.ndarray:
    """(S, sides, 2) superellipse cross-sections (|n/a|^p + |z/b|^p = 1) for `sweep`."""
    t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    cn = np.sign(c) * np.abs(c) ** (2.0 / power)
    sz = np.sign(s) * np.abs(s) ** (2.0 / power)
    return np.stack([np.asarray(radii_n)[:, None] * cn, np.asarray(radii_z)[:, None] * sz], axis=-1)


def along_x(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh turned so that its +z axis points along +x (long objects made by `revolve` lie down)."""
    return transformed(mesh, rotation([0, 1, 0], np.pi / 2))


def cylinder_z(radius: float, height: float, center=(0.0, 0.0, 0.0), sections: int = 48) -> trimesh.Trimesh:
    mesh = creation.cylinder(radius=radius, height=height, sections=sections)
    mesh.apply_translation(center)
    return _oriented(mesh)


def union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    """Boolean union with manifold3d (watertight in, watertight out)."""
    return _boolean("union", meshes)


def difference(a: trimesh.Trimesh, *others: trimesh.Trimesh) -> trimesh.Trimesh:
    """Boolean `a` minus all `others` with manifold3d."""
    return _boolean("difference", (a, *others))


# Offsets tried, in metres, when parts touch exactly: manifold3d then returns a pinch (two
# vertices at one point) that vertex merging turns into a non-manifold edge. Moving the
# second and later parts by a few micrometres separates the touch; which manifold3d version
# made the pinch decides whether it is needed.
_NUDGES_M = (0.0, 2e-6, 1e-5, 5e-5)
_NUDGE_DIR = np.array([0.48, 0.6, 0.64])


def _boolean(operation: str, meshes) -> trimesh.Trimesh:
    op = trimesh.boolean.union if operation == "union" else trimesh.boolean.difference
    for nudge in _NUDGES_M:
        parts = list(meshes) if nudge == 0 else [meshes[0]] + [
            transformed(m, translation(_NUDGE_DIR * nudge * (i + 1))) for i, m in enumerate(meshes[1:])]
        out = _oriented(op(parts, engine="manifold"))
        if out.is_watertight and out.is_winding_consistent:
            return out
    raise RuntimeError(f"boolean {operation} of {len(meshes)} parts gives no closed solid")


def transformed(mesh: trimesh.Trimesh, matrix: np.ndarray) -> trimesh.Trimesh:
    out = mesh.copy()
    out.apply_transform(matrix)
    return out


def rotation(axis, angle: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(angle, axis)


def translation(offset) -> np.ndarray:
    return trimesh.transformations.translation_matrix(offset)


def _oriented(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces, process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh
