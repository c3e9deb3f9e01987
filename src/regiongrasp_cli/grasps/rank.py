"""Best K of N: measure every sampled grasp, rank by `metrics.score.quality_score`, keep K.

The N grasps are measured with the same code as the run's report (`metrics.evaluate`, from a
temporary folder holding just what it reads), so a kept grasp's score can be recomputed from
its row in report.json. Ties keep the sampling order (a stable sort on -score).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import replace

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.result import GraspSet
from regiongrasp_cli.metrics.options import MetricsOptions


def check_top_k(top_k: int | None, num_grasps: int) -> None:
    """Refuse --top-k outside 1..N with one line."""
    if top_k is None:
        return
    if top_k <= 0:
        raise InputError(f"--top-k must be positive, got {top_k}")
    if top_k > num_grasps:
        raise InputError(f"--top-k {top_k} is more than the {num_grasps} grasps sampled (-n); use --top-k <= -n")


def measure_grasps(grasps: GraspSet, options: MetricsOptions = MetricsOptions()) -> list[dict]:
    """Per-grasp metric rows (`metrics.evaluate.evaluate_runs`) of an in-memory grasp set."""
    from regiongrasp_cli.metrics.evaluate import evaluate_runs
    from regiongrasp_cli.rundir.read import load_run
    from regiongrasp_cli.rundir.write import write_measurable

    if grasps.obj.mesh.is_point_cloud:
        options = replace(options, cloud_only=True)
    folder = tempfile.mkdtemp(prefix="regiongrasp-rank-")
    try:
        write_measurable(grasps.run_content(), folder)
        return evaluate_runs([load_run(folder, cloud_only=options.cloud_only)], options)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def rank_order(scores: np.ndarray) -> np.ndarray:
    """Indices that sort scores (N,) best first; ties in sample order. -> (N,) int."""
    return np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")


def select_top_k(grasps: GraspSet, top_k: int, options: MetricsOptions = MetricsOptions()) -> GraspSet:
    """The `top_k` best grasps of `grasps` by quality score, in rank order; each carries its
    `ranking` entry (sample_index, score) and its headline metrics."""
    from regiongrasp_cli.grasps.measure import GRASP_KEYS
    from regiongrasp_cli.metrics.score import quality_score

    check_top_k(top_k, len(grasps))
    rows = measure_grasps(grasps, options)
    scores = np.array([quality_score(r) for r in rows])
    order = rank_order(scores)[:top_k]
    ranked = replace(
        grasps,
        metrics=[{k: r[k] for k in GRASP_KEYS if k in r} for r in rows],
        ranking=[{"sample_index": i, "score": round(float(s), 6)} for i, s in enumerate(scores)],
    )
    kept = ranked.subset(order)
    meta = dict(kept.meta)
    meta["top_k"] = {"k": int(top_k), "of": len(grasps), "score": "metrics.score.quality_score (see metrics/README.md)",
                     "simulated": bool(options.simulate), "grip_tested": bool(options.grip)}
    return replace(kept, meta=meta)
