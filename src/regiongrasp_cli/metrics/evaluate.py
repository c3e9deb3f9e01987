"""Metrics over whole runs: evaluate every grasp of `rundir.read.RunInput` run folders, in
parallel processes if asked (each keeps the runs it has read and their object geometry).
One folder is one object and one region, so it is one DivDist group."""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from regiongrasp_cli.metrics.geometry import ObjectGeometry
from regiongrasp_cli.metrics.grasp import evaluate_grasp, object_signed_distances
from regiongrasp_cli.metrics.holding import (
    GripSetup, forget_objects, hand_transforms, held_object_keys, holding_object, open_hand_joints,
)
from regiongrasp_cli.metrics.options import MetricsOptions
from regiongrasp_cli.metrics.shapes import convex_parts, occupancy_cache_file
from regiongrasp_cli.rundir.format import GRASPS_NPZ
from regiongrasp_cli.rundir.read import RunInput, load_run

CHUNK = 4
"""Grasps per task sent to a worker process."""
TASKS_PER_WORKER = 50
"""Tasks a worker gets before its pool is replaced (pybullet leaks memory per hand mesh)."""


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


def _state_key(folder: str, cloud_only: bool, variant: str = "") -> str:
    return f"{folder}|{os.stat(Path(folder) / GRASPS_NPZ).st_mtime_ns}|{cloud_only}|{variant}"


def _remember(run: RunInput, cloud_only: bool) -> None:
    """Keep a run the caller has already loaded as this process's state for its folder, so
    that evaluating it in-process does not read the folder a second time."""
    key = _state_key(str(run.folder), cloud_only, run.variant)
    if key not in _RUNS:
        _RUNS[key] = (run, _geometry(run))


@contextmanager
def _remembered(runs: Sequence[RunInput], cloud_only: bool):
    """The runs as this process's state while the block evaluates them, forgotten after with
    the holding objects made for them: an object's distance trees are the largest thing
    metrics holds, and the report and viewer written next need the memory."""
    before, objects = set(_RUNS), held_object_keys()
    try:
        for run in runs:
            _remember(run, cloud_only)
        yield
    finally:
        for key in set(_RUNS) - before:
            del _RUNS[key]
        forget_objects(objects)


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


def evaluate_indices(folder: str, indices: Sequence[int], options: MetricsOptions,
                     jlv: Sequence[float | None] | None = None, variant: str = "",
                     transforms: np.ndarray | None = None) -> list[dict]:
    """Metrics of some grasps of one run folder, as dicts (runs in a worker or in-process);
    `variant` as in `load_run`; `transforms` (n, 16, 4, 4) the grasps' joint transforms
    (`holding.hand_transforms`), without which there is no grip test."""
    from scipy.spatial import cKDTree

    from regiongrasp_cli.physics.simulate import get_simulator

    run, geom = _state(folder, options.cloud_only, variant)
    simulator = parts = None
    if geom is not None and options.simulate:
        simulator = get_simulator(options.sim)
        parts = convex_parts(run, options.convex_hull_only)
    tree = mask = None
    if geom is None:
        tree = cKDTree(run.points)
        mask = np.zeros(len(run.points), bool)
        mask[run.region_point_ids] = True
    holding = grip = None
    if geom is not None and (options.closure or options.grip):
        # the convex parts (trimesh on a new object) only for the grip test
        shape = convex_parts(run, options.convex_hull_only) if options.grip and transforms is not None else None
        holding = holding_object(run.object_key, run.object_vertices, run.object_faces, shape,
                                 distance=geom.distance if geom.sign == "winding" else None)
        if options.grip and transforms is not None:
            grip = GripSetup(open_hand_joints(), shape, options.grip_settings)
        _ = holding.surface  # the closure's normals before the winding tree: a lower peak (`MeshDistance.closest`)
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
            holding=holding, grip=grip, joint_transforms=None if grip is None else transforms[n],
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
        tf = hand_transforms(run)[0] if options.grip and not run.is_point_cloud else None
        for start in range(0, run.num_grasps, CHUNK):
            idx = list(range(start, min(start + CHUNK, run.num_grasps)))
            tasks.append((str(run.folder), idx, None if jlv is None else [float(jlv[i]) for i in idx], run.variant,
                          None if tf is None else tf[idx]))
    results: dict[int, list[dict]] = {}
    if (workers <= 1 or len(tasks) <= 1) and progress is None:
        # In-process without a progress bar: each run's grasps as one task (one signed-distance
        # query for all of them); the same rows as chunk by chunk.
        merged: dict[tuple[str, str], tuple[str, list, list | None, str, list | None]] = {}
        for folder, idx, jl, variant, tf in tasks:
            if (folder, variant) not in merged:
                merged[(folder, variant)] = (folder, [], None if jl is None else [], variant, None if tf is None else [])
            m = merged[(folder, variant)]
            m[1].extend(idx)
            if m[2] is not None:
                m[2].extend(jl)
            if m[4] is not None:
                m[4].append(tf)
        tasks = [(f, i, j, v, None if tf is None else np.concatenate(tf)) for f, i, j, v, tf in merged.values()]
        with _remembered(runs, options.cloud_only):
            for t, (folder, idx, jl, variant, tf) in enumerate(tasks):
                results[t] = evaluate_indices(folder, idx, options, jl, variant, tf)
    elif workers <= 1 or len(tasks) <= 1:
        with _remembered(runs, options.cloud_only):  # in-process: the runs as the caller read them
            for t, (folder, idx, jl, variant, tf) in enumerate(tasks):
                results[t] = evaluate_indices(folder, idx, options, jl, variant, tf)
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
                if options.simulate or options.closure or options.grip:
                    convex_parts(run, options.convex_hull_only)

        ctx = multiprocessing.get_context("spawn")
        # Fresh pools for each round of tasks bound the per-worker leak. Not max_tasks_per_child:
        # on Python 3.11-3.13 the pool deadlocks once a worker retires with tasks still queued
        # (CPython gh-115634).
        round_size = workers * TASKS_PER_WORKER
        for first in range(0, len(tasks), round_size):
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = {pool.submit(evaluate_indices, folder, idx, options, jl, variant, tf): t
                           for t, (folder, idx, jl, variant, tf) in enumerate(tasks) if first <= t < first + round_size}
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    if progress:
                        progress(len(results[futures[fut]]))
    return [row for t in range(len(tasks)) for row in results[t]]
