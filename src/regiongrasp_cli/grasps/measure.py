"""Measure a run folder while it is still being written: the metrics report goes in with the
grasps, and each grasp's metrics are copied into grasps.json."""

from __future__ import annotations

import json
from pathlib import Path

from regiongrasp_cli.metrics.run import MetricsOptions

# Per-grasp values copied into grasps.json (the full rows stay in report.json).
GRASP_KEYS = ("cr", "region_contact", "in_contact", "contact_area_cm2", "iv_cm3", "depth_cm", "gd_cm",
              "joint_limit_violation", "fingers_in_contact")


def measure_folder(folder: Path, options: MetricsOptions = MetricsOptions(), name: str | None = None) -> dict:
    """Compute the metrics of the generate folder `folder`, write report.json/.md beside the
    grasps and add each grasp's headline values to grasps.json. Returns the report."""
    from regiongrasp_cli.metrics.report import write_report
    from regiongrasp_cli.metrics.run import build_report, evaluate_runs, load_run

    doc = json.loads((folder / "grasps.json").read_text())
    cloud = bool(doc.get("mesh", {}).get("is_point_cloud"))
    if cloud:
        from dataclasses import replace

        options = replace(options, cloud_only=True)
    run = load_run(folder, cloud_only=options.cloud_only)
    if name is not None:
        from dataclasses import replace

        run = replace(run, name=name)
    rows = evaluate_runs([run], options)
    notes = ["object is a point cloud: contact, penetration and simulation were not measured"] if cloud else []
    report = build_report([run], rows, options, notes=notes)
    report["inputs"][0]["folder"] = name or run.name
    write_report(report, folder)
    for grasp, row in zip(doc["grasps"], rows):
        grasp["metrics"] = {k: row[k] for k in GRASP_KEYS if k in row}
    (folder / "grasps.json").write_text(json.dumps(doc, indent=1) + "\n")
    return report
