"""Read a run folder: its files one by one (`read_doc`, `read_report`, `read_arrays`,
`read_object`, each checked by `rundir.check`; one-line InputError naming the file otherwise),
and the whole folder in metres as the metrics take it (`load_run` -> `RunInput`; `find_runs`
finds folders). Every JSON file of a run folder is parsed by `read_json` (`inputs.read_json`: bounded nesting).

What the metrics read: `grasps.npz` (vertices (K, V, 3), faces, sealed_faces, object_points
(N, 3), region_point_ids (P,), vs_<set>, hand parameters, and `unit_scale`, metres per file
unit), `object.obj` (absent when the object was a point cloud: grasps.json's
mesh.is_point_cloud says which, `read_object`), `grasps.json` and, checked only, `report.json`.
One folder is one object and one region.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli import inputs
from regiongrasp_cli.inputs import file_kind
from regiongrasp_cli.limits import check_npz
from regiongrasp_cli.outputs import far_from_origin
from regiongrasp_cli.rundir.check import check_run_arrays, check_run_counts, check_run_doc
from regiongrasp_cli.rundir.format import FORMAT, GRASPS_JSON, GRASPS_NPZ, OBJECT_OBJ, REPORT_JSON



def _require_regular(path: Path, context: str = "") -> None:
    """InputError unless `path` is a regular file (or a link to one), saying what it is instead;
    context ends the message."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise InputError(f"{path} does not exist{context}") from None
    except OSError as exc:
        raise InputError(f"{path} cannot be read ({exc.strerror or exc}){context}") from None
    kind = file_kind(mode)
    if kind is not None:
        raise InputError(f"{path} is {kind}, not a regular file{context}")


def read_json(path: Path):
    """The parsed content of a run folder's JSON file at `path` (grasps.json, report.json):
    a one-line InputError when it is not a regular file, else `inputs.read_json`."""
    path = Path(path)
    _require_regular(path)
    return inputs.read_json(path)


def read_doc(folder: Path, required: bool = True) -> dict:
    """grasps.json of a run folder (`read_json`), checked (`check_run_doc`).

    required: the folder must have one, of this FORMAT, with a "grasps" list (what the viewer
    draws); else a missing file reads as {} and the format is not asked (the metrics need
    only the arrays)."""
    path = Path(folder) / GRASPS_JSON
    if not os.path.lexists(path):
        if required:
            raise InputError(f"{folder} is not a generate output folder: it has no {GRASPS_JSON}")
        return {}
    doc = read_json(path)
    if required:
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise InputError(f"{path} is not a generate result (format {found!r}, expected {FORMAT!r})")
        if not isinstance(doc.get("grasps"), list):
            raise InputError(f"{path} has no 'grasps' list")
    return check_run_doc(doc, path)


def read_report(folder: Path) -> dict:
    """report.json of a run folder (the metrics report, `read_json`): a JSON object, or {}
    when the folder has none."""
    path = Path(folder) / REPORT_JSON
    if not os.path.lexists(path):
        return {}
    doc = read_json(path)
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object, got {type(doc).__name__}")
    return doc


def read_arrays(folder: Path, required: Sequence[str], vertices_key: str = "vertices") -> dict[str, np.ndarray]:
    """Every array of a run folder's grasps.npz (no pickles), checked (`check_run_arrays`,
    with the hands under `vertices_key`); InputError when one of `required` is absent."""
    path = Path(folder) / GRASPS_NPZ
    if not path.is_file():
        raise InputError(f"{folder} has no {GRASPS_NPZ} (is it the output folder of `regiongrasp generate`?)")
    check_npz(path)  # bounded before anything is inflated
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # zipfile, zlib and numpy each raise their own types
        raise InputError(f"{path} is not a readable npz file ({type(exc).__name__}: {exc})") from None
    missing = [k for k in required if k not in arrays]
    if missing:
        raise InputError(f"{path} lacks the array{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))}")
    check_run_arrays(arrays, path, vertices_key=vertices_key)
    return arrays


def read_object(folder: Path, doc: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """The object mesh of a run folder: object.obj's vertices and faces (`read_object_mesh`),
    or None when the object is a point cloud. doc: the folder's grasps.json (`read_doc`).

    - mesh.is_point_cloud true: a point cloud; object.obj is not read.
    - false: a mesh; an object.obj that is missing, not a regular file, unreadable or without
      triangle faces is an InputError naming it (never drawn or measured as a point cloud).
    - absent (no grasps.json): a mesh when object.obj exists (checked the same), else a cloud.
    """
    path = Path(folder) / OBJECT_OBJ
    declared = doc.get("mesh", {}).get("is_point_cloud")
    if declared is not None and not isinstance(declared, bool):
        raise InputError(f"{Path(folder) / GRASPS_JSON}: mesh.is_point_cloud must be true or false, got {declared!r}")
    if declared or (declared is None and not os.path.lexists(path)):
        return None
    said = "; grasps.json says the object is a mesh" if declared is False else ""
    _require_regular(path, said)
    vertices, faces = read_object_mesh(path)
    if len(faces) == 0:
        raise InputError(f"{path} holds no triangle faces ({len(vertices)} vertices read: not an OBJ mesh){said}")
    return vertices, faces


_LAST_OBJECT: list = []  # [(file identity, (vertices, faces))]: the object.obj read last


def read_object_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 vertices and (F, 3) int64 faces (F may be 0) of an object.obj, in file
    order: numpy for a plain triangle OBJ (what generate writes; `mesh.obj.read_plain_obj`,
    the same arrays as trimesh), else trimesh without processing.

    The arrays are read-only and kept for the next call on the same file (same inode, size
    and modification time): `metrics`, the report and the viewer it rewrites read one run
    folder several times, and a 2 M-face object.obj takes seconds to parse."""
    info = os.stat(path)
    identity = (os.path.realpath(path), info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns)
    if _LAST_OBJECT and _LAST_OBJECT[0][0] == identity:
        return _LAST_OBJECT[0][1]
    vertices, faces = _parse_object_mesh(path)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise InputError(f"{path}: a face indexes past the {len(vertices)} vertices")
    if not np.isfinite(vertices).all():
        raise InputError(f"{path}: object vertices contain NaN or infinity")
    vertices.setflags(write=False)
    faces.setflags(write=False)
    _LAST_OBJECT[:] = [(identity, (vertices, faces))]
    return vertices, faces


def _parse_object_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from regiongrasp_cli.mesh.obj import read_plain_obj

    try:
        plain = read_plain_obj(path)
    except (OSError, ValueError) as exc:  # ValueError: not UTF-8 text, or a number numpy cannot parse
        raise InputError(f"{path}: cannot read the object mesh ({type(exc).__name__}: {exc})") from None
    if plain is not None:
        return np.asarray(plain[0], dtype=np.float64), np.asarray(plain[1], dtype=np.int64)
    import trimesh

    try:
        loaded = trimesh.load(path, file_type="obj", force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on a bad file
        raise InputError(f"{path}: cannot read the object mesh ({type(exc).__name__}: {exc})") from None
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    return np.asarray(loaded.vertices, dtype=np.float64), faces


@dataclass(frozen=True, eq=False)
class RunInput:
    """One generate output folder, in metres; a mesh far from its own origin for its size
    (`outputs.far_from_origin`) moved to its centre: positions are the file frame's minus
    `origin`, so the metrics' float32 maths (signed distances, the hand layer, simulation)
    keep their precision.

    vertices : (K, V, 3); faces : (F, 3); sealed_faces : (F', 3); vertex_sets : name -> ids;
    points : (N, 3); region_point_ids : (P,); object_vertices : (Vo, 3) or None (point cloud);
    object_faces : (Fo, 3) or None; hand_pose : (K, 45) or None; joint_limit_violation : (K,)
    or None; global_orient (K, 3), betas (K, B), transl (K, 3) metres: the other hand
    parameters, or None (the grip test poses the hand's joints from them); object_key : sha256 of the object file and its unit scale (or of the cloud);
    variant : "" for the folder's grasps, or the npz prefix of another set of hands of the
    same run (`before_refine`: the sampled hands of a `generate --refine` run);
    origin : (3,) float64 metres that every position here is relative to: zeros, or for a far
    object its bounding-box centre in the file frame (of the mesh's vertices, or the cloud's points).
    """

    folder: Path
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    sealed_faces: np.ndarray
    vertex_sets: dict
    points: np.ndarray
    region_point_ids: np.ndarray
    object_vertices: np.ndarray | None
    object_faces: np.ndarray | None
    hand_id: str
    hand_pose: np.ndarray | None
    joint_limit_violation: np.ndarray | None
    object_key: str
    variant: str = ""
    global_orient: np.ndarray | None = None
    betas: np.ndarray | None = None
    transl: np.ndarray | None = None
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def num_grasps(self) -> int:
        return len(self.vertices)

    @property
    def is_point_cloud(self) -> bool:
        return self.object_faces is None


def load_run(folder: str | Path, cloud_only: bool = False, variant: str = "") -> RunInput:
    """Read and check one generate output folder; raise InputError naming what is wrong.

    variant: read the hands stored under that npz prefix (`<variant>_vertices`,
    `<variant>_hand_pose`) instead of the folder's grasps; the object and region are shared."""
    folder = Path(folder)
    npz_path = folder / GRASPS_NPZ
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder")
    vkey = f"{variant}_vertices" if variant else "vertices"
    data = read_arrays(folder, (vkey, "faces", "sealed_faces", "object_points", "region_point_ids", "vs_thumb_pulp"),
                       vertices_key=vkey)
    meta = read_doc(folder, required=False)
    check_run_counts(meta, data, folder, vertices_key=vkey)
    scale = float(data.get("unit_scale", 1.0))  # checked positive and finite
    verts = np.asarray(data[vkey], dtype=np.float64) * scale
    if not np.isfinite(verts).all():
        raise InputError(f"{npz_path}: hand vertices contain NaN or infinity")
    faces = np.asarray(data["faces"])
    sealed = np.asarray(data["sealed_faces"])
    for name, f in (("faces", faces), ("sealed_faces", sealed)):
        if len(f) == 0:  # the rest of a triangle mesh's layout is check_run_arrays'
            raise InputError(f"{npz_path} {name}: needs triangle faces of shape (F, 3), got {f.shape} "
                             "(a point cloud cannot be used for surface metrics)")
    sets = {k[3:]: np.asarray(v, dtype=np.int64) for k, v in data.items() if k.startswith("vs_")}
    points = np.asarray(data["object_points"], dtype=np.float64) * scale
    region = np.asarray(data["region_point_ids"]).reshape(-1)

    read_report(folder)  # checked with the rest: `metrics` reads the seed of the report it replaces
    obj = read_object(folder, meta)
    ov = of = None
    if obj is None:
        if not cloud_only:
            why = "grasps.json says so" if meta.get("mesh", {}).get("is_point_cloud") else f"it has no {OBJECT_OBJ}"
            raise InputError(
                f"{folder}: the object is a point cloud ({why}): contact, penetration and simulation need a "
                "triangle mesh; pass --cloud-only for CR and diversity only"
            )
        key = hashlib.sha256(np.ascontiguousarray(points).tobytes()).hexdigest()
    else:
        obj_path = folder / OBJECT_OBJ
        ov, of = obj[0] * scale, obj[1]
        if not np.isfinite(ov).all():
            raise InputError(f"{obj_path}: object vertices contain NaN or infinity")
        key = hashlib.sha256(obj_path.read_bytes() + f"|scale={scale!r}".encode()).hexdigest()
    # A far object's centre, from its content alone (the caches keyed by `key` hold it centred).
    basis = points if ov is None else ov
    origin = (basis.min(axis=0) + basis.max(axis=0)) / 2.0 if far_from_origin(basis) else np.zeros(3)
    verts, points = verts - origin, points - origin
    ov = None if ov is None else ov - origin
    pkey = f"{variant}_hand_pose" if variant else "hand_pose"
    hand_pose = np.asarray(data[pkey], dtype=np.float64) if pkey in data else None
    jkey = f"{variant}_joint_limit_violation" if variant else "joint_limit_violation"
    jlv = np.asarray(data[jkey], dtype=np.float64) if jkey in data else None
    hand_id = str(meta.get("hand", {}).get("id", data.get("hand_id", "unknown")))
    params = {name: (np.asarray(data[k], dtype=np.float64) if k in data else None)
              for name, k in (("global_orient", f"{variant}_global_orient" if variant else "global_orient"),
                              ("betas", "betas"),  # the hand's shape: shared by a run's variants
                              ("transl", f"{variant}_transl" if variant else "transl"))}
    if params["transl"] is not None:
        params["transl"] = params["transl"] - origin  # metres, like the vertices it moves
    return RunInput(folder, folder.name, verts, faces.astype(np.int64), sealed.astype(np.int64), sets, points,
                    region.astype(np.int64), ov, of, hand_id, hand_pose, jlv, key, variant, **params, origin=origin)


def find_runs(paths: Sequence[str | Path]) -> list[Path]:
    """Run folders among `paths`: a folder with grasps.npz, or its direct subfolders that have one
    (never a hidden one: see below)."""
    found: list[Path] = []
    for p in map(Path, paths):
        if (p / GRASPS_NPZ).is_file():
            found.append(p)
        elif p.is_dir():
            # hidden entries are never results: `.NAME.*.partial` folders are writes in progress
            # (or left by a killed process) and `.NAME.*.old` replaced ones being removed
            subs = sorted(q for q in p.iterdir() if not q.name.startswith(".") and (q / GRASPS_NPZ).is_file())
            if not subs:
                raise InputError(f"{p} has no {GRASPS_NPZ}, nor subfolders with one")
            found.extend(subs)
        else:
            raise InputError(f"{p} does not exist")
    return found
