"""Metrics over whole runs: read `generate` output folders, evaluate every grasp (in parallel
processes if asked), and assemble the report (per-grasp values + summary).

A run folder is the agreed generate output: `grasps.npz` (vertices (K, V, 3), faces,
sealed_faces, object_points (N, 3), region_point_ids (P,), vs_<set>, hand parameters, and
`unit_scale`, metres per file unit), `object.obj` (absent when the object was a point cloud)
and `grasps.json`. Everything is converted to metres here. One folder is one object and one
region, so it is one DivDist group.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from regiongrasp_cli.errors import InputError, RegionGraspWarning
from regiongrasp_cli.grasps.check import check_run_arrays, check_run_doc
from regiongrasp_cli.metrics.diversity import cluster_diversity, div_dist
from regiongrasp_cli.metrics.geometry import ObjectGeometry, as_mesh_arrays
from regiongrasp_cli.metrics.grasp import evaluate_grasp, object_signed_distances
from regiongrasp_cli.metrics.summary import summarise
from regiongrasp_cli.physics.simulate import SimSettings

REPORT_FORMAT = "regiongrasp-metrics/1"
CHUNK = 4
"""Grasps per task sent to a worker process."""
TASKS_PER_WORKER = 50
"""Tasks a worker gets before its pool is replaced (pybullet leaks memory per hand mesh)."""


@dataclass(frozen=True)
class MetricsOptions:
    """What to compute. `cloud_only` allows point-cloud objects (CR and diversity only); `iv`
    False leaves out IV (and with it CCA/IV), `simulate` False the displacement test: the
    other values are computed by the same code either way (`tier_options` names the two tiers).
    `contact` False measures the thumb pulp's signed distances only (region contact) and leaves
    out in_contact, contact area, finger contact and depth, which need every hand vertex's."""

    simulate: bool = True
    strict: bool = False
    sim: SimSettings = field(default_factory=SimSettings)
    seed: int = 0
    kmeans_k: int = 20
    cloud_only: bool = False
    convex_hull_only: bool = False
    contact: bool = True
    iv: bool = True

    @property
    def tier(self) -> str:
        """"full" (every value), "quick" (`tier_options("quick")`) or "partial" (other subsets)."""
        parts = (self.contact, self.iv, self.simulate)
        return "full" if all(parts) else "quick" if not any(parts) else "partial"


TIERS = ("quick", "full")
"""The metric sets of `generate --metrics` (metrics/README.md, "Quick and full reports").
quick (generate's default): CR and strict region contact (the thumb pulp's nearest cloud points
and its ~50 vertices' signed distances), joint limits, DivDist and the cluster entropy, about
0.1 s for 20 grasps on the mug. full (`--metrics full`, `regiongrasp metrics OUTDIR`): also
in contact, contact area, finger contact and depth (every hand vertex's signed distance,
0.2-0.4 s for 20 grasps), IV with CCA/IV (0.3 s) and the pybullet displacement test (GD,
sim_failed, gd_stable; 35 steps with the hand a static concave mesh, about 1.8 s)."""


def tier_options(tier: str, *, simulate: bool = True, seed: int = 0) -> MetricsOptions:
    """MetricsOptions of a tier: "quick" (CR, region contact, joint limits, diversity) or
    "full" (everything; the simulation unless `simulate` is False)."""
    if tier not in TIERS:
        raise InputError(f"metrics tier must be one of {', '.join(TIERS)}, got {tier!r}")
    if tier == "quick":
        return MetricsOptions(simulate=False, contact=False, iv=False, seed=seed)
    return MetricsOptions(simulate=simulate, seed=seed)


LEFT_OUT = {  # option -> the report's values it adds
    "contact": ("in_contact", "contact_area_cm2", "finger_contact", "num_fingers_in_contact", "depth_cm"),
    "iv": ("iv_cm3", "cca_iv"),
    "simulate": ("gd_cm", "sim_failed", "gd_stable"),
}


def left_out(options: MetricsOptions) -> list[str]:
    """The report values that `options` leaves out (empty for the full set; `strict` and
    ground truth are extras, not counted)."""
    if options.cloud_only:
        return []  # a point cloud has no surface metrics at all (the report's note says so)
    return [key for flag, keys in LEFT_OUT.items() if not getattr(options, flag) for key in keys]


@dataclass(frozen=True, eq=False)
class RunInput:
    """One generate output folder, in metres.

    vertices : (K, V, 3); faces : (F, 3); sealed_faces : (F', 3); vertex_sets : name -> ids;
    points : (N, 3); region_point_ids : (P,); object_vertices : (Vo, 3) or None (point cloud);
    object_faces : (Fo, 3) or None; hand_pose : (K, 45) or None; joint_limit_violation : (K,)
    or None; object_key : sha256 of the object file and its unit scale (or of the cloud);
    variant : "" for the folder's grasps, or the npz prefix of another set of hands of the
    same run (`before_refine`: the sampled hands of a `generate --refine` run).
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

    @property
    def num_grasps(self) -> int:
        return len(self.vertices)

    @property
    def is_point_cloud(self) -> bool:
        return self.object_faces is None


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of an OBJ, in file order: numpy for a plain triangle OBJ (what
    generate writes; `mesh.obj.read_plain_obj`, the same arrays as trimesh), else trimesh
    without processing."""
    from regiongrasp_cli.mesh.obj import read_plain_obj

    plain = read_plain_obj(path)
    if plain is not None:
        return np.asarray(plain[0], dtype=np.float64), np.asarray(plain[1], dtype=np.int64)
    import trimesh

    try:
        loaded = trimesh.load(path, file_type="obj", force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on a bad file
        raise InputError(f"{path}: cannot read the object mesh ({type(exc).__name__}: {exc})") from None
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    return np.asarray(loaded.vertices, dtype=np.float64), faces


def load_run(folder: str | Path, cloud_only: bool = False, variant: str = "") -> RunInput:
    """Read and check one generate output folder; raise InputError naming what is wrong.

    variant: read the hands stored under that npz prefix (`<variant>_vertices`,
    `<variant>_hand_pose`) instead of the folder's grasps; the object and region are shared."""
    folder = Path(folder)
    npz_path = folder / "grasps.npz"
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder")
    if not npz_path.is_file():
        raise InputError(f"{folder} has no grasps.npz (is it the output folder of `regiongrasp generate`?)")
    try:
        with np.load(npz_path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as exc:
        raise InputError(f"{npz_path}: cannot read ({type(exc).__name__}: {exc})") from None
    vkey = f"{variant}_vertices" if variant else "vertices"
    for key in (vkey, "faces", "sealed_faces", "object_points", "region_point_ids", "vs_thumb_pulp"):
        if key not in data:
            raise InputError(f"{npz_path} lacks the array '{key}'")
    check_run_arrays(data, npz_path, vertices_key=vkey)
    meta = {}
    if (folder / "grasps.json").is_file():
        try:
            meta = json.loads((folder / "grasps.json").read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"{folder / 'grasps.json'}: not valid JSON ({exc})") from None
        check_run_doc(meta, folder / "grasps.json")
    scale = float(data.get("unit_scale", 1.0))
    if not np.isfinite(scale) or scale <= 0:
        raise InputError(f"{npz_path}: unit_scale must be a positive number, got {scale}")
    verts = np.asarray(data[vkey], dtype=np.float64) * scale
    if verts.ndim != 3 or verts.shape[2] != 3 or len(verts) == 0:
        raise InputError(f"{npz_path}: vertices must be (K, V, 3) with K >= 1, got {verts.shape}")
    if not np.isfinite(verts).all():
        raise InputError(f"{npz_path}: hand vertices contain NaN or infinity")
    num_v = verts.shape[1]
    faces = np.asarray(data["faces"])
    sealed = np.asarray(data["sealed_faces"])
    for name, f in (("faces", faces), ("sealed_faces", sealed)):
        as_mesh_arrays(verts[0], f, f"{npz_path} {name}")
    sets = {k[3:]: np.asarray(v, dtype=np.int64) for k, v in data.items() if k.startswith("vs_")}
    for name, ids in sets.items():
        if ids.size and (ids.min() < 0 or ids.max() >= num_v):
            raise InputError(f"{npz_path}: vertex set '{name}' has ids outside 0..{num_v - 1}")
    points = np.asarray(data["object_points"], dtype=np.float64) * scale
    region = np.asarray(data["region_point_ids"]).reshape(-1)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise InputError(f"{npz_path}: object_points must be (N, 3), got {points.shape}")
    for name in ("object_points", "object_normals", "global_orient", "hand_pose", "betas", "transl"):
        if name in data and data[name].dtype.kind == "f" and not np.isfinite(data[name]).all():
            raise InputError(f"{npz_path}: {name} contains NaN or infinity")
    if region.size and (not np.issubdtype(region.dtype, np.integer) or region.min() < 0 or region.max() >= len(points)):
        raise InputError(f"{npz_path}: region_point_ids must be integers in 0..{len(points) - 1}")

    obj_path = folder / "object.obj"
    is_cloud = bool(meta.get("mesh", {}).get("is_point_cloud", False))
    ov = of = None
    if obj_path.is_file() and not is_cloud:
        ov, of = _read_obj(obj_path)
        ov = ov * scale
        if not np.isfinite(ov).all():
            raise InputError(f"{obj_path}: object vertices contain NaN or infinity")
        key = hashlib.sha256(obj_path.read_bytes() + f"|scale={scale!r}".encode()).hexdigest()
        if len(of) == 0:
            is_cloud = True
    else:
        is_cloud = True
        key = hashlib.sha256(np.ascontiguousarray(points).tobytes()).hexdigest()
    if is_cloud:
        ov = of = None
        if not cloud_only:
            raise InputError(
                f"{folder}: the object is a point cloud (no triangle faces in object.obj): contact, "
                "penetration and simulation need a triangle mesh; pass --cloud-only for CR and diversity only"
            )
    pkey = f"{variant}_hand_pose" if variant else "hand_pose"
    hand_pose = np.asarray(data[pkey], dtype=np.float64) if pkey in data else None
    jkey = f"{variant}_joint_limit_violation" if variant else "joint_limit_violation"
    jlv = np.asarray(data[jkey], dtype=np.float64) if jkey in data else None
    hand_id = str(meta.get("hand", {}).get("id", data.get("hand_id", "unknown")))
    return RunInput(folder, folder.name, verts, faces.astype(np.int64), sealed.astype(np.int64), sets, points,
                    region.astype(np.int64), ov, of, hand_id, hand_pose, jlv, key, variant)


def find_runs(paths: Sequence[str | Path]) -> list[Path]:
    """Run folders among `paths`: a folder with grasps.npz, or its direct subfolders that have one."""
    found: list[Path] = []
    for p in map(Path, paths):
        if (p / "grasps.npz").is_file():
            found.append(p)
        elif p.is_dir():
            subs = sorted(q for q in p.iterdir() if (q / "grasps.npz").is_file())
            if not subs:
                raise InputError(f"{p} has no grasps.npz, nor subfolders with one")
            found.extend(subs)
        else:
            raise InputError(f"{p} does not exist")
    return found


def joint_limit_violations(run: RunInput) -> tuple[np.ndarray | None, str]:
    """Per-grasp joint-limit violation (radians) from the hand layer, and where it came from.

    Taken from the npz when the generator stored it; else computed by the hand layer
    (`regiongrasp_cli.hand.limits.joint_limit_violation`) for the bundled open hand.
    """
    if run.joint_limit_violation is not None:
        return run.joint_limit_violation, "grasps.npz"
    if run.hand_pose is None or not run.hand_id.startswith("open-hand"):
        return None, f"not available for hand '{run.hand_id}'"
    try:
        import torch

        from regiongrasp_cli.hand import load_hand
        from regiongrasp_cli.hand.limits import joint_limit_violation
    except ImportError:
        return None, "hand layer not installed"
    asset = load_hand("open")
    value = joint_limit_violation(
        torch.as_tensor(run.hand_pose, dtype=torch.float64),
        torch.as_tensor(asset.joint_axes, dtype=torch.float64),
        torch.as_tensor(asset.joint_limits, dtype=torch.float64),
    )
    return value.numpy(), "hand layer (open hand limits)"


# ---------------------------------------------------------------- per-process evaluation state
_RUNS: dict[str, tuple[RunInput, ObjectGeometry | None]] = {}
_PARTS: dict[tuple[str, bool], object] = {}  # (object key, hull only) -> physics.simulate.ObjectShape


def _convex_parts(run: RunInput, hull_only: bool):
    """The run's object as the simulator takes it (physics.simulate.ObjectShape: convex parts'
    hulls and centre of mass), cached per process and on disk.

    The parts come from the objects package's on-disk geometry cache (`objects.cache.
    ensure_geometry`: V-HACD parts of at most 64 vertices, built once per mesh, shared between
    processes and runs), read with safetensors' numpy loader so that worker processes need not
    import torch; without that package, the convex hull capped at 64 vertices. The shape made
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
    from regiongrasp_cli.metrics.geometry import _save_npz_atomic
    from regiongrasp_cli.physics.simulate import ObjectShape

    cache = shape_cache_file(run, hull_only)
    if cache.is_file():
        try:
            with np.load(cache, allow_pickle=False) as z:
                return ObjectShape.from_arrays({k: z[k] for k in z.files})
        except Exception:  # zipfile/numpy errors, a refused pickle, missing keys: rebuilt below
            pass
    import trimesh

    mesh = trimesh.Trimesh(run.object_vertices, run.object_faces, process=False)
    parts = None
    if not hull_only and convex_decomposition_available():
        from safetensors.numpy import load_file

        from regiongrasp_cli.objects.cache import ensure_geometry

        t = load_file(str(ensure_geometry(mesh) / "geometry.safetensors"))
        parts, v0, f0 = [], 0, 0
        for nv, nf in zip(t["convex_vertex_counts"].tolist(), t["convex_face_counts"].tolist()):
            parts.append(trimesh.Trimesh(t["convex_vertices"][v0:v0 + nv], t["convex_faces"][f0:f0 + nf],
                                         process=False))
            v0, f0 = v0 + nv, f0 + nf
    shape = ObjectShape.from_parts(parts if parts else [capped_hull(mesh.vertices, 64)])
    _save_npz_atomic(str(cache), shape.to_arrays())
    return shape


def capped_hull(points: np.ndarray, max_vertices: int = 64):
    """Convex hull of at most `max_vertices` of the hull's vertices, spread by farthest-point
    sampling (pybullet's cost grows with hull size: 564 vertices cost 10x 64)."""
    import trimesh

    hull = trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))
    v = np.asarray(hull.vertices)
    if len(v) <= max_vertices:
        return hull
    chosen = [int(np.argmax(np.linalg.norm(v - v.mean(0), axis=1)))]
    dist = np.linalg.norm(v - v[chosen[0]], axis=1)
    for _ in range(max_vertices - 1):
        chosen.append(int(np.argmax(dist)))
        dist = np.minimum(dist, np.linalg.norm(v - v[chosen[-1]], axis=1))
    return trimesh.convex.convex_hull(v[chosen])


def convex_decomposition_available() -> bool:
    try:
        from regiongrasp_cli.objects.cache import ensure_geometry  # noqa: F401
    except ImportError:
        return False
    return True


def _state_key(folder: str, cloud_only: bool, variant: str = "") -> str:
    return f"{folder}|{os.stat(Path(folder) / 'grasps.npz').st_mtime_ns}|{cloud_only}|{variant}"


def _remember(run: RunInput, cloud_only: bool) -> None:
    """Keep a run the caller has already loaded as this process's state for its folder, so
    that evaluating it in-process does not read the folder a second time."""
    key = _state_key(str(run.folder), cloud_only, run.variant)
    if key not in _RUNS:
        _RUNS[key] = (run, _geometry(run))


def _geometry(run: RunInput) -> ObjectGeometry | None:
    if run.is_point_cloud:
        return None
    return ObjectGeometry.build(run.object_vertices, run.object_faces, run.points, run.region_point_ids)


def _state(folder: str, cloud_only: bool, variant: str = "") -> tuple[RunInput, ObjectGeometry | None]:
    """The run and its object geometry, loaded once per process (keyed by path and mtime)."""
    key = _state_key(folder, cloud_only, variant)
    if key not in _RUNS:
        run = load_run(folder, cloud_only=cloud_only, variant=variant)
        _RUNS[key] = (run, _geometry(run))
    return _RUNS[key]


def occupancy_cache_file(run: RunInput) -> str:
    """Where the IV occupancy grid of a run's object is cached (user cache folder)."""
    from regiongrasp_cli.resources import cache_dir

    return str(cache_dir() / "metrics" / f"occupancy-{run.object_key[:32]}-1mm.npz")


def evaluate_indices(folder: str, indices: Sequence[int], options: MetricsOptions,
                     jlv: Sequence[float | None] | None = None, variant: str = "") -> list[dict]:
    """Metrics of some grasps of one run folder, as dicts (runs in a worker or in-process);
    `variant` as in `load_run`."""
    from scipy.spatial import cKDTree

    from regiongrasp_cli.physics.simulate import get_simulator

    run, geom = _state(folder, options.cloud_only, variant)
    simulator = parts = None
    if geom is not None and options.simulate:
        simulator = get_simulator(options.sim)
        parts = _convex_parts(run, options.convex_hull_only)
    tree = mask = None
    if geom is None:
        tree = cKDTree(run.points)
        mask = np.zeros(len(run.points), bool)
        mask[run.region_point_ids] = True
    cache = occupancy_cache_file(run) if geom is not None else None
    object_sd, sd_share = None, 0.0
    if geom is not None and len(indices):
        start = time.perf_counter()
        hands = run.vertices[list(indices)]
        if not options.contact:  # the thumb pulp alone (region contact)
            hands = hands[:, np.asarray(run.vertex_sets["thumb_pulp"], dtype=np.int64)]
        object_sd = object_signed_distances(hands, geom)  # (n, V) or (n, P), one query
        sd_share = (time.perf_counter() - start) / len(indices)
    rows = []
    for n, i in enumerate(indices):
        g = evaluate_grasp(
            run.vertices[i], run.faces, run.sealed_faces, run.vertex_sets, geom,
            tree=tree, region_mask=mask, simulator=simulator, parts=parts,
            object_key=run.object_key, strict=options.strict,
            joint_limit_violation=None if jlv is None else jlv[n], occupancy_cache=cache,
            object_sd=None if object_sd is None else object_sd[n], contact=options.contact, iv=options.iv,
        )
        if object_sd is not None:  # the shared query's time, split evenly
            g.timings["contact"] = g.timings.get("contact", 0.0) + sd_share
        rows.append({"run": run.name, "index": int(i), **g.to_dict()})
    return rows


def evaluate_runs(
    runs: Sequence[RunInput],
    options: MetricsOptions,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list[dict]:
    """Per-grasp metric dicts for every grasp of every run, in run then grasp order.

    workers > 1 spreads chunks of CHUNK grasps over that many spawned processes (each loads
    a run folder once, keeps one pybullet client, and is replaced after TASKS_PER_WORKER
    chunks). `progress(n)` is called with the number of grasps just finished.
    """
    tasks = []
    for run in runs:
        jlv, _ = joint_limit_violations(run)
        for start in range(0, run.num_grasps, CHUNK):
            idx = list(range(start, min(start + CHUNK, run.num_grasps)))
            tasks.append((str(run.folder), idx, None if jlv is None else [float(jlv[i]) for i in idx], run.variant))
    results: dict[int, list[dict]] = {}
    if (workers <= 1 or len(tasks) <= 1) and progress is None:
        # In-process without a progress bar: each run's grasps as one task (one signed-distance
        # query for all of them); the same rows as chunk by chunk.
        merged: dict[tuple[str, str], tuple[str, list, list | None, str]] = {}
        for folder, idx, jl, variant in tasks:
            if (folder, variant) not in merged:
                merged[(folder, variant)] = (folder, [], None if jl is None else [], variant)
            m = merged[(folder, variant)]
            m[1].extend(idx)
            if m[2] is not None:
                m[2].extend(jl)
        tasks = list(merged.values())
        for run in runs:
            _remember(run, options.cloud_only)
        for t, (folder, idx, jl, variant) in enumerate(tasks):
            results[t] = evaluate_indices(folder, idx, options, jl, variant)
    elif workers <= 1 or len(tasks) <= 1:
        for t, (folder, idx, jl, variant) in enumerate(tasks):
            results[t] = evaluate_indices(folder, idx, options, jl, variant)
            if progress:
                progress(len(idx))
    else:
        import multiprocessing

        # Build each object's occupancy grid and convex parts once, here, so that the workers
        # read them from the disk caches instead of building them side by side.
        for run in runs:
            _, geom = _state(str(run.folder), options.cloud_only, run.variant)
            if geom is not None and options.iv:
                geom.occupancy(cache_file=occupancy_cache_file(run))
                if options.simulate:
                    _convex_parts(run, options.convex_hull_only)

        ctx = multiprocessing.get_context("spawn")
        # Fresh pools for each round of tasks bound the per-worker leak. Not max_tasks_per_child:
        # on Python 3.11-3.13 the pool deadlocks once a worker retires with tasks still queued
        # (CPython gh-115634).
        round_size = workers * TASKS_PER_WORKER
        for first in range(0, len(tasks), round_size):
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = {pool.submit(evaluate_indices, folder, idx, options, jl, variant): t
                           for t, (folder, idx, jl, variant) in enumerate(tasks) if first <= t < first + round_size}
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    if progress:
                        progress(len(results[futures[fut]]))
    return [row for t in range(len(tasks)) for row in results[t]]


DEFINITIONS = {
    "cr": "Condition hit rate (paper): each thumb-pulp vertex's nearest point of the resampled object cloud; "
          "CR = |unique picked points in the region| / |unique picked points|. Fraction; cr_percent = 100 x mean.",
    "region_contact": "Strict region contact: some thumb-pulp vertex with signed distance <= 5 mm (within 5 mm "
                      "outside, or inside) whose nearest cloud point is in the region.",
    "in_contact": "Some hand vertex within 5 mm of the object surface or inside it.",
    "contact_area_cm2": "CA: hand surface in contact, cm^2: each triangle of the open hand mesh gives a third of "
                        "its area to each vertex; sum over vertices with signed distance <= 5 mm.",
    "finger_contact": "Per finger (finger_* vertex groups) and palm: some vertex of the group in contact (5 mm).",
    "iv_cm3": "IV: 1 mm grid (cell centres, lattice anchored at the object's bounding-box corner) over the "
              "intersection of the hand's and object's bounding boxes; cells inside both the sealed hand and the "
              "object by fast winding number > 0.5; count x 1 mm^3, in cm^3.",
    "depth_cm": "Penetration depth: deepest hand vertex inside the object, max(0, -min signed distance), cm.",
    "gd_cm": "Grasp displacement, ObMan recipe in pybullet: hand static concave mesh, object convex parts 1 kg, "
             "1/240 s x 35 steps, 150 solver iterations, gravity 9.8 m/s^2 along gravity_axis, friction 3, "
             "restitution 0 (hand) / 0.5 (object); distance moved by the object's centre of mass, cm; 10 cm "
             "when the simulation fails. gd_stable: GD < 3 cm. Unheld, an object falls 10.7 cm.",
    "strict_gd_cm": "Largest displacement over gravity along +-x, +-y, +-z, 400 steps (1.67 s) each, object reset "
                    "between directions; a direction stops once the object has moved 10 cm. strict_stable: < 3 cm.",
    "joint_limit_violation": "Sum over joints and axes of the angle beyond the hand's anatomical limits, radians "
                             "(computed by the hand layer).",
    "cca_iv": "CCA/IV (paper) = mean CR x mean CA / mean IV over all grasps, cm^-1; null when mean IV is 0.",
    "gdr": "GDR (paper) = mean GD of these grasps / mean GD of the ground-truth grasps given with --ground-truth.",
    "divdist": "DivDist (paper): per run folder (object + region), samples shuffled (seeded) and split into two "
               "halves paired in order; per pair d2 = mean over hand vertices of the squared distance. rms_mm "
               "(the DivDist reported) = mean over pairs of sqrt(d2) in mm; mse_mm2 = mean d2 in mm^2; "
               "paper_scale = mean per-coordinate MSE in m^2 x 1000 (the magnitude of the paper's numbers); "
               "folders averaged with equal weight.",
    "cluster": "k-means (k = 20, capped at the number of grasps; scipy kmeans2, best of 10 seeded k-means++ starts) on hand "
               "vertices in the object frame relative to the object cloud's mean, flattened, in cm; entropy "
               "(nats) of the cluster-size histogram, normalised by log k, and the mean distance to the centre.",
}


def build_report(
    runs: Sequence[RunInput],
    rows: Sequence[dict],
    options: MetricsOptions,
    gd_ground_truth: Sequence[float] | None = None,
    notes: Sequence[str] = (),
    full_command: str | None = None,
) -> dict:
    """The report document: inputs, settings, definitions, summary and every per-grasp row.

    When `options` leave values out (`left_out`), `left_out` lists them and gives
    `full_command`, the command that writes the full report (e.g. `regiongrasp metrics DIR`)."""
    from regiongrasp_cli import __version__

    summary = summarise(rows, gd_ground_truth)
    labels = np.concatenate([np.full(r.num_grasps, i) for i, r in enumerate(runs)])
    verts = np.concatenate([r.vertices for r in runs])
    centred = np.concatenate([r.vertices - r.points.mean(0) for r in runs]) * 100.0
    summary["divdist"] = asdict(div_dist(verts, labels, seed=options.seed))
    summary["cluster"] = asdict(cluster_diversity(centred.reshape(len(centred), -1), k=options.kmeans_k,
                                                  seed=options.seed))
    notes = list(notes)
    if len(rows) < 5 * options.kmeans_k:
        notes.append(f"cluster entropy over {len(rows)} grasps with k = {summary['cluster']['k']} is near its "
                     f"maximum by construction; it needs many more grasps than clusters (at least {5 * options.kmeans_k})")
    timing_keys = sorted({k for r in rows for k in r.get("timings", {})})
    summary["seconds_per_grasp"] = {
        k: float(np.median([r["timings"][k] for r in rows if k in r.get("timings", {})])) for k in timing_keys
    }
    summary["seconds_per_grasp"]["total"] = float(np.median([sum(r.get("timings", {}).values()) for r in rows]))
    missing = left_out(options)
    return {
        "format": REPORT_FORMAT,
        "tool_version": __version__,
        "tier": options.tier,
        "left_out": {"values": missing, "command": full_command} if missing else None,
        "inputs": [{"folder": str(r.folder), "name": r.name, "num_grasps": r.num_grasps, "hand_id": r.hand_id,
                    "object_sha256": r.object_key, "point_cloud": r.is_point_cloud} for r in runs],
        "settings": {"simulate": options.simulate, "contact": options.contact, "iv": options.iv,
                     "strict": options.strict, "seed": options.seed,
                     "kmeans_k": options.kmeans_k, "cloud_only": options.cloud_only,
                     "convex_parts": "convex hull, 64 vertices" if options.convex_hull_only or not convex_decomposition_available()
                     else "objects.cache (V-HACD, <= 64 vertices a part)",
                     "sim": asdict(options.sim), "contact_threshold_mm": 5.0, "grid_pitch_mm": 1.0},
        "notes": list(notes),
        "definitions": DEFINITIONS,
        "summary": summary,
        "grasps": list(rows),
    }


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def report_json(report: dict) -> str:
    """The report as JSON text (NaN and infinity written as null)."""

    def clean(x):
        if isinstance(x, float) and not np.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(json.loads(json.dumps(report, default=_json_default))), indent=1) + "\n"


def warn_once_about_parts(options: MetricsOptions) -> str | None:
    """A note (and a warning) when pybullet will get the convex hull instead of convex parts."""
    if not options.simulate or options.convex_hull_only or convex_decomposition_available():
        return None
    msg = ("convex decomposition (regiongrasp_cli.objects) is not installed: simulating each "
           "object as its convex hull (capped at 64 vertices), which holds concave objects too well")
    warnings.warn(msg, RegionGraspWarning)
    return msg


def default_workers() -> int:
    return max(1, min(4, (os.cpu_count() or 1)))
