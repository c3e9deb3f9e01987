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


def cylinder_z(radius: float, height: float, center=(0.0, 0.0, 0.0), sections: int = 48) -> trimesh.Trimesh:
    mesh = creation.cylinder(radius=radius, height=height, sections=sections)
    mesh.apply_translation(center)
    return _oriented(mesh)


def union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    """Boolean union with manifold3d (watertight in, watertight out)."""
    return _oriented(trimesh.boolean.union(list(meshes), engine="manifold"))


def difference(a: trimesh.Trimesh, *others: trimesh.Trimesh) -> trimesh.Trimesh:
    """Boolean `a` minus all `others` with manifold3d."""
    return _oriented(trimesh.boolean.difference([a, *others], engine="manifold"))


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
