"""Convex parts of an object for pybullet: V-HACD (pybullet's `vhacd`), hulls capped in size.

Simulation cost grows with hull vertex count (an uncapped part costs about 10x more in
pybullet's displacement test), so every part has at most `max_hull_vertices` vertices:
V-HACD is asked for that, and any hull still over the cap is re-hulled from a farthest-point
subset of its vertices (`geometry.hull.capped_hull_points`). If V-HACD fails or returns nothing, the object's convex hull (capped
the same way) is the single part.
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings

import numpy as np
import trimesh

from regiongrasp_cli.errors import RegionGraspWarning
from regiongrasp_cli.geometry.hull import capped_hull_points


def _run_vhacd(src: str, dst: str, log: str, **options) -> None:
    """pybullet.vhacd(src -> dst) without its console output.

    pybullet prints its build time and V-HACD its progress from C++ (buffers that are only
    flushed at process exit, onto stdout, our machine-readable channel), so on POSIX the call
    runs in a forked child whose stdout/stderr go to /dev/null and which exits without
    flushing. Elsewhere it runs in process.
    """
    if not hasattr(os, "fork"):
        import pybullet

        pybullet.vhacd(src, dst, log, **options)
        return
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # child
        code = 1
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            import pybullet

            pybullet.vhacd(src, dst, log, **options)
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"V-HACD exited with status {os.waitstatus_to_exitcode(status)}")


def cap_hull(points: np.ndarray, max_vertices: int) -> trimesh.Trimesh:
    """Convex hull of `points` (P, 3) with at most `max_vertices` vertices (`geometry.hull`)."""
    return trimesh.convex.convex_hull(capped_hull_points(points, max_vertices))


def _vhacd(mesh: trimesh.Trimesh, max_hull_vertices: int, resolution: int) -> list[trimesh.Trimesh]:
    """V-HACD parts of `mesh` (before capping); [] if it wrote nothing."""
    with tempfile.TemporaryDirectory(prefix="regiongrasp-vhacd-") as tmp:
        src, dst, log = (os.path.join(tmp, n) for n in ("in.obj", "out.obj", "log.txt"))
        with open(src, "w") as fh:
            fh.write(trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_color=False,
                                                     include_texture=False, header=None))
        # coarser plane search and hull sampling than V-HACD's defaults (4, 4): about 1.5x
        # faster on thin-walled objects (bowls), with fewer, similar parts
        _run_vhacd(src, dst, log, resolution=resolution, maxNumVerticesPerCH=max_hull_vertices,
                   planeDownsampling=8, convexhullDownsampling=8)
        if not os.path.isfile(dst):
            return []
        loaded = trimesh.load(dst, force="scene", process=False, group_material=False, split_object=True)
        geoms = list(loaded.geometry.values()) if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = []
    for g in geoms:
        for piece in g.split(only_watertight=False) if len(g.faces) else []:
            if len(piece.vertices) >= 4:
                parts.append(piece)
    return parts


def convex_parts(mesh: trimesh.Trimesh, max_hull_vertices: int = 64, resolution: int = 50_000) -> list[trimesh.Trimesh]:
    """Convex pieces covering `mesh` (metres), each a closed hull with <= max_hull_vertices
    vertices, ordered by decreasing volume."""
    if max_hull_vertices < 4:
        raise ValueError(f"max_hull_vertices must be at least 4, got {max_hull_vertices}")
    try:
        raw = _vhacd(mesh, max_hull_vertices, resolution)
    except Exception as exc:  # pybullet missing or V-HACD failure: fall back to one hull
        warnings.warn(f"V-HACD failed ({exc}); using the convex hull", RegionGraspWarning)
        raw = []
    parts = []
    for piece in raw:
        try:
            hull = cap_hull(piece.vertices, max_hull_vertices)
        except Exception:  # flat or degenerate piece (qhull refuses): skip it
            continue
        if hull.volume > 1e-12:
            parts.append(hull)
    if not parts:
        parts = [cap_hull(mesh.vertices, max_hull_vertices)]
    parts.sort(key=lambda h: -h.volume)
    return parts
