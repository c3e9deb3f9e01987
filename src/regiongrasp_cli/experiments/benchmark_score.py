"""The benchmark's scoring: the ground truth's folders, every grasp scored in one pass by
`metrics.evaluate`, and one report and table row per row (protocol: `experiments.benchmark`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.experiments.benchmark import BenchmarkOptions, BenchmarkRow
from regiongrasp_cli.experiments.benchmark_generate import RowSpec
from regiongrasp_cli.experiments.benchmark_table import row_values
from regiongrasp_cli.metrics.options import MetricsOptions

GROUND_TRUTH = "ground-truth"
"""The ground truth's folder name (beside the rows')."""


def ground_truth_folders(options: BenchmarkOptions, object_ids: list[str], work: Path, notes: list[str]) -> list[Path]:
    """The ground truth's run folders of the benchmark's objects under work/ground-truth (none
    without --gt); a note in `notes` for the objects it lacks, InputError when it has none."""
    if options.ground_truth is None:
        return []
    from regiongrasp_cli.experiments.dataset import write_dataset_runs
    from regiongrasp_cli.dataset.format import read_grasp_dataset

    have = set(np.asarray(read_grasp_dataset(options.ground_truth).arrays["object_id"]).astype(str))
    covered = [o for o in object_ids if o in have]
    if not covered:
        raise InputError(f"--gt {options.ground_truth} has no grasps of the benchmark's objects "
                         f"({', '.join(object_ids[:4])}{', ...' if len(object_ids) > 4 else ''})")
    missing = [o for o in object_ids if o not in have]
    if missing:
        notes.append(f"no ground truth for {len(missing)} of {len(object_ids)} objects "
                     f"({', '.join(missing)}): GDR uses the ground truth of the other objects")
    (work / GROUND_TRUTH).mkdir()
    return write_dataset_runs(options.ground_truth, work / GROUND_TRUTH, covered)


def score_rows(
    folders: dict[str, list[Path]],
    gt_folders: list[Path],
    metrics: MetricsOptions,
    workers: int,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[dict[str, tuple[list, list]], float]:
    """Score every folder in one pass (one pool of workers): per row name (the ground truth's
    GROUND_TRUTH) its runs and per-grasp rows, and the seconds it took; progress ("scoring",
    grasps done, grasps in all)."""
    from regiongrasp_cli.metrics.evaluate import evaluate_runs
    from regiongrasp_cli.rundir.read import load_run

    all_runs = [(name, load_run(f)) for name, fs in folders.items() for f in fs]
    all_runs += [(GROUND_TRUTH, load_run(f)) for f in gt_folders]
    total = sum(r.num_grasps for _, r in all_runs)
    scored = 0

    def advance(n: int) -> None:
        nonlocal scored
        scored += n
        if progress:
            progress("scoring", scored, total)

    t_score = time.perf_counter()
    per_grasp = evaluate_runs([r for _, r in all_runs], metrics, workers=workers, progress=advance)
    seconds = time.perf_counter() - t_score
    by_row: dict[str, tuple[list, list]] = {}
    at = 0
    for name, run in all_runs:
        runs, rows = by_row.setdefault(name, ([], []))
        runs.append(run)
        rows.extend(per_grasp[at: at + run.num_grasps])
        at += run.num_grasps
    return by_row, seconds


def table_rows(
    options: BenchmarkOptions,
    specs: list[RowSpec],
    by_row: dict[str, tuple[list, list]],
    weights: list[Path],
    metrics: MetricsOptions,
    notes: list[str],
    reports_to: Path | None,
) -> list[BenchmarkRow]:
    """One table row per row spec, then the ground truth's when it was scored; each row's
    report written to reports_to/<row name> unless reports_to is None."""
    from regiongrasp_cli.metrics.report import write_report
    from regiongrasp_cli.metrics.build import build_report

    gd_gt = None
    rows_of = [(s.label, s.kind, s.weights_index, s.name) for s in specs]
    if GROUND_TRUTH in by_row:
        gd_gt = [r["gd_cm"] for r in by_row[GROUND_TRUTH][1] if r.get("gd_cm") is not None]
        rows_of.append((f"ground truth ({Path(options.ground_truth).name})", "ground truth", None, GROUND_TRUTH))
    table = []
    for label, kind, wi, name in rows_of:
        runs, rows = by_row[name]
        report = build_report(runs, rows, metrics, gd_ground_truth=None if kind == "ground truth" else gd_gt,
                              notes=notes)
        if reports_to is not None:  # reports kept only with the per-run outputs (histograms cost a second each)
            write_report(report, reports_to / name)
        table.append(BenchmarkRow(label, kind, None if wi is None else str(weights[wi]), len(rows),
                                  row_values(report["summary"], kind == "ground truth"), report["summary"]))
    return table
