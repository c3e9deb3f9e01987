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


def clamp_hand(overlap: float = 0.001, shift=(0.0, 0.0, 0.0)):
    """A "hand" of two 1 x 4.4 x 4.4 cm slabs pressing the +-x faces of a 4 cm cube at the origin.

    Returns (vertices (16, 3), faces (24, 3), vertex_sets): thumb pulp = the left slab's inner
    face, finger_thumb = the left slab, finger_index = the right slab.
    """
    import numpy as np

    left = box((0.01, 0.044, 0.044), (-0.025 + overlap, 0.0, 0.0))
    right = box((0.01, 0.044, 0.044), (0.025 - overlap, 0.0, 0.0))
    verts = np.concatenate([left.vertices, right.vertices]) + np.asarray(shift)
    faces = np.concatenate([left.faces, right.faces + 8])
    inner = np.flatnonzero(np.isclose(left.vertices[:, 0], -0.02 + overlap))
    sets = {"thumb_pulp": inner, "finger_thumb": np.arange(8), "finger_index": np.arange(8, 16),
            "palm": np.arange(0)}
    return verts, faces, sets


def write_run(folder, hand_vertices, faces, vertex_sets, obj=None, points=None, region_ids=None,
              unit_scale: float = 1.0, point_cloud: bool = False, sealed_faces=None):
    """Write a minimal folder in the agreed `generate` output format (grasps.npz, object.obj,
    grasps.json). hand_vertices : (K, V, 3) in file units; obj : trimesh in file units."""
    import json
    from pathlib import Path

    import numpy as np

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    k = len(hand_vertices)
    if obj is None:
        obj = box((0.04, 0.04, 0.04))
    if points is None:
        points = np.asarray(obj.sample(512, seed=0)) if hasattr(obj, "sample") else np.asarray(obj.vertices)
    if region_ids is None:
        region_ids = np.flatnonzero(points[:, 0] < 0.0)
    arrays = {
        "vertices": np.asarray(hand_vertices, np.float32),
        "faces": np.asarray(faces, np.int64),
        "sealed_faces": np.asarray(faces if sealed_faces is None else sealed_faces, np.int64),
        "object_points": np.asarray(points, np.float32),
        "object_normals": np.zeros_like(points, dtype=np.float32),
        "region_point_ids": np.asarray(region_ids, np.int64),
        "global_orient": np.zeros((k, 3), np.float32),
        "hand_pose": np.zeros((k, 45), np.float32),
        "betas": np.zeros((k, 10), np.float32),
        "transl": np.zeros((k, 3), np.float32),
        "unit_scale": np.float64(unit_scale),
        **{f"vs_{n}": np.asarray(v, np.int64) for n, v in vertex_sets.items()},
    }
    np.savez_compressed(folder / "grasps.npz", **arrays)
    if point_cloud:
        meta_mesh = {"is_point_cloud": True}
    else:
        lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in obj.vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in obj.faces]
        (folder / "object.obj").write_text("\n".join(lines) + "\n")
        meta_mesh = {"is_point_cloud": False}
    (folder / "grasps.json").write_text(json.dumps({"format": "regiongrasp-generate/1", "mesh": meta_mesh,
                                                     "hand": {"id": "test-clamp"}}))
    return folder
