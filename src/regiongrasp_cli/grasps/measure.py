"""Measure a run folder: the metrics report goes in beside the grasps, and each grasp's metrics
are copied into grasps.json. `generate` does it while the folder is still being written (its
quick report by default); `regiongrasp metrics OUTDIR` does it again in place (the full report,
replacing the quick one).

A `--refine` run also holds the sampled hands (npz prefix `before_refine`): they are measured
too, and the report and every grasp carry both (`before_refine` blocks)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

from regiongrasp_cli.metrics.options import MetricsOptions
from regiongrasp_cli.rundir.format import BEFORE_REFINE

# Per-grasp values copied into grasps.json (the full rows stay in report.json).
GRASP_KEYS = ("cr", "region_contact", "in_contact", "contact_area_cm2", "iv_cm3", "depth_cm", "gd_cm",
              "sim_failed", "epsilon", "force_closure", "grip_held", "grip_success", "grip_max_cm",
              "joint_limit_violation", "num_fingers_in_contact", "finger_contact")


def grasp_metrics(row: dict, old: dict | None, missing: Sequence[str]) -> dict:
    """A grasp's `metrics` block of grasps.json from its report row: the GRASP_KEYS it has,
    except the values this report left out (`missing`), which keep what the grasp had (the
    full values `--top-k` measured to rank it) or are absent."""
    old = old or {}
    return {k: (old[k] if k in missing else row[k]) for k in GRASP_KEYS
            if (k in old if k in missing else k in row)}


def measure_folder(folder: Path, options: MetricsOptions = MetricsOptions(), name: str | None = None, *,
                   full_command: str | None = None, notes: Sequence[str] = (), workers: int = 1,
                   progress: Callable[[int], None] | None = None, viewer: bool = False,
                   atomic: bool = True, rows: Sequence[dict] | None = None) -> dict:
    """Compute the metrics of the generate folder `folder`, write report.json/.md beside the
    grasps and add each grasp's headline values to grasps.json. Returns the report.

    full_command: the command that writes the full report, named in a report that leaves
    values out. viewer: also rewrite viewer.html (it shows grasps.json's metrics). Everything
    is computed before the first file is replaced; each file is replaced atomically, report.json
    last, so a report.json saying "full" comes with full grasps.json, viewer and report.md.
    atomic False writes plainly: for generate's folder, which is itself temporary until complete.
    rows: the folder's grasps' metric rows when already measured with `options` (the Python
    API measures as it generates, `grasps.rank.measure_grasps`): used instead of measuring again."""
    from regiongrasp_cli.metrics.build import build_report
    from regiongrasp_cli.metrics.evaluate import evaluate_runs
    from regiongrasp_cli.metrics.options import left_out
    from regiongrasp_cli.metrics.report import write_report
    from regiongrasp_cli.outputs import atomic_write_text
    from regiongrasp_cli.rundir.read import load_run, read_doc

    doc = read_doc(folder)
    cloud = bool(doc.get("mesh", {}).get("is_point_cloud"))
    if cloud:
        options = replace(options, cloud_only=True)
    run = load_run(folder, cloud_only=options.cloud_only)
    if name is not None:
        run = replace(run, name=name)
    if rows is None:
        rows = evaluate_runs([run], options, workers=workers, progress=progress)
    else:
        if len(rows) != run.num_grasps:
            raise ValueError(f"{len(rows)} metric rows for {run.num_grasps} grasps")
        rows = [{**row, "run": run.name} for row in rows]
    notes = list(notes)
    if cloud:
        notes.append("object is a point cloud: contact, penetration and simulation were not measured")
    before_rows = None
    if "refine" in doc:
        before = replace(load_run(folder, cloud_only=options.cloud_only, variant=BEFORE_REFINE), name=run.name)
        before_rows = evaluate_runs([before], options, workers=workers, progress=progress)
        notes.append("grasps were refined (--refine): the figures are those of the refined hands; "
                     "'Before refinement' gives the sampled hands' figures")
    report = build_report([run], rows, options, notes=notes, full_command=full_command)
    report["inputs"][0]["folder"] = name or run.name
    if before_rows is not None:
        before_report = build_report([before], before_rows, options)
        report[BEFORE_REFINE] = {"refine": doc["refine"], "summary": before_report["summary"],
                                 "grasps": before_rows}
    missing = left_out(options)
    # What the grasps' metrics blocks hold (the viewer says so beside them); report.json has the rest.
    doc["metrics_report"] = {"tier": options.tier, "left_out": missing, "command": full_command if missing else None}
    for i, (grasp, row) in enumerate(zip(doc["grasps"], rows)):
        grasp["metrics"] = grasp_metrics(row, grasp.get("metrics"), missing)
        if before_rows is not None:
            old = grasp.get(BEFORE_REFINE, {}).get("metrics")
            grasp[BEFORE_REFINE] = {"metrics": grasp_metrics(before_rows[i], old, missing)}
    text = json.dumps(doc, indent=1) + "\n"
    if atomic:
        atomic_write_text(folder / "grasps.json", text)
    else:
        (folder / "grasps.json").write_text(text)
    if viewer:
        from regiongrasp_cli.view import write_viewer

        write_viewer(folder, atomic=atomic)  # reads grasps.json, so after it
    write_report(report, folder, atomic=atomic)
    return report
