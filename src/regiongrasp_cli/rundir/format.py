"""The run folder's format id and file names (the layout `rundir.write` documents)."""

from __future__ import annotations

FORMAT = "regiongrasp-generate/1"
"""grasps.json's "format"."""

GRASPS_JSON = "grasps.json"
GRASPS_NPZ = "grasps.npz"
OBJECT_OBJ = "object.obj"
REGION_PLY = "region.ply"
SCENE_GLB = "scene.glb"
HANDS = "hands"
BEFORE_REFINE = "before_refine"
"""npz prefix (and grasps.json key) of the unrefined hands' arrays (with --refine)."""


def hand_name(i: int) -> str:
    """The name of grasp `i`: its node in scene.glb, its mesh hands/<name>.obj."""
    return f"grasp_{i:03d}"
