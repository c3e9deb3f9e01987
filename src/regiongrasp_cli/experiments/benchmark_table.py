"""The benchmark's table: a row's values from its run summary, the table in the layout of the
paper's Table 1 (table.md, what the command prints) and the result as JSON (benchmark.json, --json)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from regiongrasp_cli.experiments.benchmark import BenchmarkResult


def row_values(summary: dict, ground_truth: bool) -> dict:
    """The table's values from a run summary (`metrics.build.build_report(...)["summary"]`)."""
    n, r = summary["numbers"], summary["rates"]
    rc = r["region_contact"]["rate"]

    def percent(key: str) -> float | None:
        share = r.get(key, {}).get("rate")
        return None if share is None else 100.0 * share

    return {
        "CR (%)": summary["cr_percent"],
        "CCA/IV (cm^-1)": summary["cca_iv"],
        "IV (cm^3)": n["iv_cm3"]["mean"],
        "GD (cm)": n["gd_cm"]["mean"],
        "GDR": None if ground_truth else summary["gdr"],
        # The ground truth has a few grasps per region, not S samples: no diversity to measure.
        "DivDist (mm)": None if ground_truth else summary["divdist"]["rms_mm"],
        "region contact (%)": None if rc is None else 100.0 * rc,
        "CA (cm^2)": n["contact_area_cm2"]["mean"],
        "force closure (%)": percent("force_closure"),
        "grip success (%)": percent("grip_success"),
    }


def _cell(value) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.2f}"


def table_markdown(result: BenchmarkResult) -> str:
    """The table in the layout of the paper's Table 1 (method, split, then the metrics)."""
    cols = result.columns
    lines = ["| method | split | grasps | " + " | ".join(cols) + " |", "|---|---|---|" + "---|" * len(cols)]
    for row in result.rows:
        lines.append(f"| {row.label} | {result.split} | {row.num_grasps} | "
                     + " | ".join(_cell(row.values[c]) for c in cols) + " |")
    return "\n".join(lines)


def result_json(result: BenchmarkResult) -> dict:
    """The result for --json and benchmark.json: settings, objects, regions, rows, times."""

    def clean(v):
        return None if v is None or not np.isfinite(v) else float(v)

    return {
        "split": result.split,
        "settings": result.settings,
        "objects": list(result.object_ids),
        "region_anchors": result.regions,
        "columns": list(result.columns),
        "rows": [{"method": r.label, "kind": r.kind, "weights": r.weights, "grasps": r.num_grasps,
                  **{c: clean(r.values[c]) for c in result.columns},
                  "GD median (cm)": clean(r.summary["numbers"]["gd_cm"]["median"]),
                  "IV median (cm^3)": clean(r.summary["numbers"]["iv_cm3"]["median"]),
                  "epsilon mean": clean(r.summary["numbers"].get("epsilon", {}).get("mean"))}
                 for r in result.rows],
        "seconds": {k: round(v, 3) for k, v in result.seconds.items()},
        "notes": list(result.notes),
    }


def timing_line(result: BenchmarkResult, out=None) -> str:
    """One line of what ran and how long it took (the command prints it on stderr)."""
    s, settings = result.seconds, result.settings
    refined = f", of which refine {s['refine']:.0f} s" if "refine" in s else ""
    return (f"{len(result.object_ids)} objects x {settings['regions']} regions x {settings['samples']} samples; "
            f"{s['total']:.0f} s wall (generate {s['generate']:.0f} s{refined}, score {s['score']:.0f} s), "
            f"{s['cpu']:.0f} s CPU" + (f"; per-run outputs in {out}" if out is not None else ""))
