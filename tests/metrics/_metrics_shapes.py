"""Known-geometry builders shared by the metric tests: boxes and a slab "hand" on a table."""

from __future__ import annotations

import trimesh


def box(extents, centre=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Axis-aligned box mesh (8 vertices, 12 outward triangles), metres."""
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre))


def table() -> trimesh.Trimesh:
    """A 20 x 20 x 4 cm block whose top face is the plane z = 0."""
    return box((0.2, 0.2, 0.04), (0.0, 0.0, -0.02))


def slab(gap: float) -> trimesh.Trimesh:
    """A 4 x 4 x 1 cm slab centred over the origin, its bottom at z = gap (negative: sunk in)."""
    return box((0.04, 0.04, 0.01), (0.0, 0.0, gap + 0.005))
