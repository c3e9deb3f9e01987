"""The consistency checks of a run folder's grasps.npz and grasps.json (`rundir.write`'s
layout), made by its readers (`rundir.read`, for metrics and the viewer), so a mangled file
is one InputError naming the array, never a crash deep inside a KD-tree or an einsum.

Shapes: K grasps, V hand vertices, F faces, N object points, P region points.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError

PER_GRASP = {"global_orient": 3, "hand_pose": 45, "transl": 3}  # (K, width)


def _numeric(path, name: str, a: np.ndarray) -> None:
    if a.dtype.kind not in "biuf":
        raise InputError(f"{path}: {name} must hold numbers, not {a.dtype}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise InputError(f"{path}: {name} contains NaN or infinity")


def _ids(path, name: str, a: np.ndarray, bound: int, what: str) -> None:
    if a.ndim != 1 or a.dtype.kind not in "iu":
        raise InputError(f"{path}: {name} must be a 1-D array of integers, got {a.dtype} {a.shape}")
    if a.size and (a.min() < 0 or a.max() >= bound):
        raise InputError(f"{path}: {name} has ids outside 0..{bound - 1} ({what})")


def check_run_arrays(arrays: dict[str, np.ndarray], path: str | Path, vertices_key: str = "vertices") -> None:
    """InputError unless the arrays are numeric, finite and consistent with each other:
    vertices (K, V, 3) K >= 1; faces / sealed_faces (F, 3) ids < V; object_points and
    object_normals (N, 3) N >= 1; region_point_ids (P,) ids < N; vs_* ids < V; the hand
    parameters (K, ...); unit_scale a positive number. Keys the caller needs but are absent
    are the caller's to report; arrays present are all checked."""
    for name, a in arrays.items():
        _numeric(path, name, np.asarray(a))
    if vertices_key in arrays:
        verts = np.asarray(arrays[vertices_key])
        if verts.ndim != 3 or verts.shape[2] != 3 or verts.shape[0] == 0 or verts.shape[1] == 0:
            raise InputError(f"{path}: {vertices_key} must be (K, V, 3) with K >= 1, got {verts.shape}")
        k, v = verts.shape[:2]
        for name in ("faces", "sealed_faces"):
            if name in arrays:
                f = np.asarray(arrays[name])
                if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
                    raise InputError(f"{path}: {name} must be (F, 3) integers, got {f.dtype} {f.shape}")
                if f.size and (f.min() < 0 or f.max() >= v):
                    raise InputError(f"{path}: {name} index past the {v} hand vertices")
        for name, a in arrays.items():
            if name.startswith("vs_"):
                _ids(path, name, np.asarray(a), v, f"{v} hand vertices")
        prefix = vertices_key[: -len("vertices")]
        for name, width in PER_GRASP.items():
            a = arrays.get(prefix + name, arrays.get(name))
            if a is not None and np.asarray(a).shape != (k, width):
                raise InputError(f"{path}: {prefix + name if prefix + name in arrays else name} must be "
                                 f"({k}, {width}), got {np.asarray(a).shape}")
        if "betas" in arrays and (np.asarray(arrays["betas"]).ndim != 2 or len(arrays["betas"]) != k):
            raise InputError(f"{path}: betas must be ({k}, B), got {np.asarray(arrays['betas']).shape}")
    n = None
    if "object_points" in arrays:
        pts = np.asarray(arrays["object_points"])
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
            raise InputError(f"{path}: object_points must be (N, 3) with N >= 1, got {pts.shape}")
        n = len(pts)
        if "object_normals" in arrays and np.asarray(arrays["object_normals"]).shape != pts.shape:
            raise InputError(f"{path}: object_normals must be {pts.shape} like object_points, "
                             f"got {np.asarray(arrays['object_normals']).shape}")
    if "region_point_ids" in arrays and n is not None:
        _ids(path, "region_point_ids", np.asarray(arrays["region_point_ids"]), n, f"{n} object points")
    if "unit_scale" in arrays:
        s = np.asarray(arrays["unit_scale"])
        if s.size != 1 or not float(s.reshape(-1)[0]) > 0:
            raise InputError(f"{path}: unit_scale must be one positive number, got {s.reshape(-1)[:3]}")


def check_run_doc(doc, path: str | Path) -> dict:
    """InputError unless grasps.json's document has the layout's types: an object whose
    "mesh", "region", "hand" and "frames" are objects and whose "grasps" is a list of objects
    (those present; which keys are required is the caller's to say). Returns doc."""
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object, got {type(doc).__name__}")
    for key in ("mesh", "region", "hand", "frames"):
        if key in doc and not isinstance(doc[key], dict):
            raise InputError(f"{path}: '{key}' must be an object, got {type(doc[key]).__name__}")
    if "grasps" in doc:
        if not isinstance(doc["grasps"], list) or not all(isinstance(g, dict) for g in doc["grasps"]):
            raise InputError(f"{path}: 'grasps' must be a list of objects")
        for g in doc["grasps"]:
            if "metrics" in g and not isinstance(g["metrics"], dict):
                raise InputError(f"{path}: a grasp's 'metrics' must be an object")
    return doc


def check_run_counts(doc: dict, arrays: dict[str, np.ndarray], folder: str | Path, vertices_key: str = "vertices") -> None:
    """InputError when grasps.json's "grasps" list and grasps.npz's hands differ in number (a
    folder pieced together from two runs): every grasp's metrics would land on another's hand."""
    if not isinstance(doc.get("grasps"), list) or vertices_key not in arrays:
        return
    listed, held = len(doc["grasps"]), len(arrays[vertices_key])
    if listed != held:
        raise InputError(f"{folder}: grasps.json lists {listed} grasps, grasps.npz holds {held}; "
                         "they are not one run's files")
