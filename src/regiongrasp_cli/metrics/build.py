"""The metrics report document: inputs, settings, definitions, summary and every per-grasp
row (`build_report`), and its JSON text (`report_json`)."""

from __future__ import annotations

import json
from dataclasses import asdict
from typing import Sequence

import numpy as np

from regiongrasp_cli.metrics.diversity import cluster_diversity, div_dist
from regiongrasp_cli.metrics.options import MetricsOptions, left_out
from regiongrasp_cli.metrics.shapes import convex_decomposition_available
from regiongrasp_cli.metrics.summary import summarise
from regiongrasp_cli.rundir.read import RunInput

REPORT_FORMAT = "regiongrasp-metrics/1"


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
    "epsilon": "Ferrari-Canny epsilon (physics.closure): contacts = hand vertices within 3 mm of the object "
               "surface or inside (at most 64, farthest-point subset), at the closest surface point with the inward "
               "normal; friction mu 0.5 as an 8-sided pyramid; wrenches (f, (p - c) x f / r), c the centre of mass, r "
               "the largest radius; distance from the origin to the nearest facet of their convex hull, 0 when the "
               "origin is not strictly inside. force_closure: epsilon > 0.001.",
    "grip_held": "Grip test (physics.grip): the hand articulated (one convex link per joint), each hinge driven "
                 "0.15 rad further closed than the grasp at <= 0.3 N m, 0.1 s to settle; then gravity along +-x, "
                 "+-y, +-z in turn, 0.5 s each from the settled state; effective friction 0.8, object 500 kg/m^3. "
                 "grip_held: directions in which the object moved < 2 cm (0-6); grip_success: all six; "
                 "grip_max_cm: the largest displacement (a direction stops once past 2 cm).",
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
                     "strict": options.strict, "closure": options.closure, "grip": options.grip,
                     "seed": options.seed,
                     "kmeans_k": options.kmeans_k, "cloud_only": options.cloud_only,
                     "convex_parts": "convex hull, 64 vertices" if options.convex_hull_only or not convex_decomposition_available()
                     else "objects.cache (V-HACD, <= 64 vertices a part)",
                     "sim": asdict(options.sim), "grip_settings": asdict(options.grip_settings),
                     "contact_threshold_mm": 5.0, "grid_pitch_mm": 1.0},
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
