"""Measure a run folder while it is still being written: the metrics report goes in with the
grasps, and each grasp's metrics are copied into grasps.json.

A `--refine` run also holds the sampled hands (npz prefix `before_refine`): they are measured
too, and the report and every grasp carry both (`before_refine` blocks)."""

from __future__ import annotations

import json
from pathlib import Path

from dataclasses import replace

from regiongrasp_cli.grasps.write import BEFORE_REFINE
from regiongrasp_cli.metrics.run import MetricsOptions

# Per-grasp values copied into grasps.json (the full rows stay in report.json).
GRASP_KEYS = ("cr", "region_contact", "in_contact", "contact_area_cm2", "iv_cm3", "depth_cm", "gd_cm",
              "sim_failed", "joint_limit_violation", "num_fingers_in_contact", "finger_contact")


def measure_folder(folder: Path, options: MetricsOptions = MetricsOptions(), name: str | None = None) -> dict:
    """Compute the metrics of the generate folder `folder`, write report.json/.md beside the
    grasps and add each grasp's headline values to grasps.json. Returns the report."""
    from regiongrasp_cli.metrics.report import write_report
    from regiongrasp_cli.metrics.run import build_report, evaluate_runs, load_run

    doc = json.loads((folder / "grasps.json").read_text())
    cloud = bool(doc.get("mesh", {}).get("is_point_cloud"))
    if cloud:
        options = replace(options, cloud_only=True)
    run = load_run(folder, cloud_only=options.cloud_only)
    if name is not None:
        run = replace(run, name=name)
    rows = evaluate_runs([run], options)
    notes = ["object is a point cloud: contact, penetration and simulation were not measured"] if cloud else []
    before_rows = None
    if "refine" in doc:
        before = replace(load_run(folder, cloud_only=options.cloud_only, variant=BEFORE_REFINE), name=run.name)
        before_rows = evaluate_runs([before], options)
        notes.append("grasps were refined (--refine): the figures are those of the refined hands; "
                     "'Before refinement' gives the sampled hands' figures")
    report = build_report([run], rows, options, notes=notes)
    report["inputs"][0]["folder"] = name or run.name
    if before_rows is not None:
        before_report = build_report([before], before_rows, options)
        report[BEFORE_REFINE] = {"refine": doc["refine"], "summary": before_report["summary"],
                                 "grasps": before_rows}
    write_report(report, folder)
    for i, (grasp, row) in enumerate(zip(doc["grasps"], rows)):
        grasp["metrics"] = {k: row[k] for k in GRASP_KEYS if k in row}
        if before_rows is not None:
            grasp[BEFORE_REFINE] = {"metrics": {k: before_rows[i][k] for k in GRASP_KEYS if k in before_rows[i]}}
    (folder / "grasps.json").write_text(json.dumps(doc, indent=1) + "\n")
    return report
