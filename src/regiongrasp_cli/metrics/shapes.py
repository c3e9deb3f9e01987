"""The object as the simulator takes it (convex parts' hulls and centre of mass) and the
on-disk caches of per-object work (that shape, the IV occupancy grid), keyed by the object."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import RegionGraspWarning
from regiongrasp_cli.geometry.hull import capped_hull_points
from regiongrasp_cli.limits import check_npz
from regiongrasp_cli.metrics.options import MetricsOptions
from regiongrasp_cli.outputs import save_cache_npz
from regiongrasp_cli.rundir.read import RunInput

_PARTS: dict[tuple[str, bool], object] = {}  # (object key, hull only) -> physics.simulate.ObjectShape


def convex_parts(run: RunInput, hull_only: bool):
    """The run's object as the simulator takes it (physics.simulate.ObjectShape: convex parts'
    hulls and centre of mass), cached per process and on disk.

    The parts are the objects package's (`objects.cache.convex_parts_of`: V-HACD parts of at
    most 64 vertices of the repaired solid, read from its geometry cache when a run built it,
    else made the same way without building the rest of that cache), read without importing
    torch; without that package, the convex hull capped at 64 vertices. The shape made
    from them is kept in the user cache (keyed by the object file's hash and the parts'
    source), so that later runs on the same object skip trimesh (~0.3 s of import) and get the
    same arrays, hence the same simulation.
    """
    key = (run.object_key, bool(hull_only))
    if key not in _PARTS:
        _PARTS[key] = _object_shape(run, hull_only)
    return _PARTS[key]


SHAPE_CACHE_VERSION = 1


def shape_cache_file(run: RunInput, hull_only: bool) -> Path:
    """Where the simulator's shape of a run's object is cached (user cache folder)."""
    from regiongrasp_cli.resources import cache_dir

    if not hull_only and convex_decomposition_available():
        from regiongrasp_cli.objects.cache import mesh_key_arrays  # the parts' cache key

        source = "vhacd-" + mesh_key_arrays(run.object_vertices, run.object_faces)[:24]
    else:
        source = "hull64"
    return cache_dir() / "metrics" / f"shape-v{SHAPE_CACHE_VERSION}-{run.object_key[:32]}-{source}.npz"


def _object_shape(run: RunInput, hull_only: bool):
    from regiongrasp_cli.physics.simulate import ObjectShape

    cache = shape_cache_file(run, hull_only)
    if cache.is_file():
        try:
            check_npz(cache)
            with np.load(cache, allow_pickle=False) as z:
                return ObjectShape.from_arrays({k: z[k] for k in z.files})
        except Exception:  # zipfile/numpy errors, a refused pickle, missing keys: rebuilt below
            pass
    import trimesh

    mesh = trimesh.Trimesh(run.object_vertices, run.object_faces, process=False)
    parts = None
    if not hull_only and convex_decomposition_available():
        from regiongrasp_cli.objects.cache import convex_parts_of

        parts = [trimesh.Trimesh(v, f, process=False) for v, f in convex_parts_of(mesh)]
    shape = ObjectShape.from_parts(parts if parts else [trimesh.convex.convex_hull(capped_hull_points(mesh.vertices, 64))])
    save_cache_npz(str(cache), shape.to_arrays())
    return shape


def convex_decomposition_available() -> bool:
    try:
        from regiongrasp_cli.objects.cache import convex_parts_of  # noqa: F401
    except ImportError:
        return False
    return True


def occupancy_cache_file(run: RunInput) -> str:
    """Where the IV occupancy grid of a run's object is cached (user cache folder)."""
    from regiongrasp_cli.resources import cache_dir

    return str(cache_dir() / "metrics" / f"occupancy-{run.object_key[:32]}-1mm.npz")


def warn_once_about_parts(options: MetricsOptions) -> str | None:
    """A note (and a warning) when pybullet will get the convex hull instead of convex parts."""
    if not options.simulate or options.convex_hull_only or convex_decomposition_available():
        return None
    msg = ("convex decomposition (regiongrasp_cli.objects) is not installed: simulating each "
           "object as its convex hull (capped at 64 vertices), which holds concave objects too well")
    warnings.warn(msg, RegionGraspWarning)
    return msg
