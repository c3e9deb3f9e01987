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
REPORT_JSON = "report.json"
"""The metrics report beside a run's files (`metrics.report.write_report`)."""
BEFORE_REFINE = "before_refine"
"""npz prefix (and grasps.json key) of the unrefined hands' arrays (with --refine)."""

RUN_FILES = frozenset({GRASPS_JSON, GRASPS_NPZ, OBJECT_OBJ, REGION_PLY, SCENE_GLB, HANDS,
                       REPORT_JSON, "report.md", "report_histograms.png", "viewer.html", "sheet.png"})
"""Every name this tool writes at a run folder's top level (generate, then metrics' reports,
view's page and render's default sheet); `--overwrite` replaces only a folder holding no other."""


def hand_name(i: int) -> str:
    """The name of grasp `i`: its node in scene.glb, its mesh hands/<name>.obj."""
    return f"grasp_{i:03d}"
