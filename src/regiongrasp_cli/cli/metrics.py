"""`regiongrasp metrics`: score generated grasps (the paper's metrics and more), write a report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json


@guarded
def metrics(
    outdirs: Annotated[list[Path], typer.Argument(help="Output folder(s) of `regiongrasp generate` (grasps.npz, object.obj, grasps.json), or folders holding such folders.")],
    *,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Folder for report.json / report.md (default: OUTDIR when there is one).")] = None,
    workers: Annotated[int, typer.Option("--workers", "-w", help="Parallel processes (1: run in this process).")] = 1,
    simulate: Annotated[bool, typer.Option("--sim/--no-sim", help="Run the pybullet displacement test.")] = True,
    strict: Annotated[bool, typer.Option("--strict", help="Also the six-direction 1.7 s stability test (about 10x the time).")] = False,
    gravity_axis: Annotated[str, typer.Option("--gravity-axis", help="Gravity direction in the object frame: -z, +z, -y, +y, -x or +x.")] = "-z",
    ground_truth: Annotated[Optional[list[Path]], typer.Option("--ground-truth", help="Folder(s) of ground-truth grasps in the same format; gives GDR.")] = None,
    cloud_only: Annotated[bool, typer.Option("--cloud-only", help="Accept point-cloud objects: CR and diversity only.")] = False,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the DivDist split and k-means.")] = 0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout.")] = False,
) -> None:
    """Score grasps: CR, region contact, contact area, finger contact, interpenetration volume and
    depth, simulated displacement, joint limits; per run CCA/IV, GDR, DivDist, cluster entropy.
    Writes report.json (every value) and report.md (tables, histograms)."""
    import os
    import sys

    from regiongrasp_cli.errors import InputError

    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    from regiongrasp_cli.physics.simulate import GRAVITY_DIRECTIONS, SimSettings

    if gravity_axis not in GRAVITY_DIRECTIONS:
        raise InputError(f"--gravity-axis must be one of {', '.join(GRAVITY_DIRECTIONS)}, got {gravity_axis!r}")
    from regiongrasp_cli.metrics.run import find_runs

    folders = find_runs(outdirs)
    if out is None:
        if len(outdirs) != 1:
            raise InputError("give --out for the report when scoring several folders")
        out = outdirs[0]
    if not out.is_dir():
        raise InputError(f"--out {out} is not an existing folder")
    if not os.access(out, os.W_OK):
        raise InputError(f"--out {out} is not writable")
    gt_folders = find_runs(ground_truth) if ground_truth else []

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from regiongrasp_cli.metrics.report import headline, write_report
    from regiongrasp_cli.metrics.run import (
        MetricsOptions,
        build_report,
        evaluate_runs,
        load_run,
        warn_once_about_parts,
    )

    options = MetricsOptions(simulate=simulate, strict=strict, sim=SimSettings(gravity_axis=gravity_axis),
                             seed=seed, cloud_only=cloud_only)
    runs = [load_run(f, cloud_only=cloud_only) for f in folders]
    gt_runs = [load_run(f) for f in gt_folders]
    if gt_runs and not simulate:
        raise InputError("--ground-truth needs the simulation (GDR compares displacements); drop --no-sim")
    notes = [n for n in [warn_once_about_parts(options)] if n]
    total = sum(r.num_grasps for r in runs) + sum(r.num_grasps for r in gt_runs)
    err = Console(stderr=True)
    with Progress(TextColumn("scoring grasps"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True, disable=not err.is_terminal) as bar:
        task = bar.add_task("grasps", total=total)
        rows = evaluate_runs(runs, options, workers=workers, progress=lambda n: bar.advance(task, n))
        gd_gt = None
        if gt_runs:
            gt_options = MetricsOptions(simulate=True, sim=options.sim, seed=seed)
            gt_rows = evaluate_runs(gt_runs, gt_options, workers=workers, progress=lambda n: bar.advance(task, n))
            gd_gt = [r["gd_cm"] for r in gt_rows if r.get("gd_cm") is not None]
    report = build_report(runs, rows, options, gd_ground_truth=gd_gt, notes=notes)
    written = write_report(report, out)
    summary = {"grasps": report["summary"]["num_grasps"], **headline(report["summary"]),
               "report": [str(p) for p in written]}
    if json_out:
        print_json({"headline": summary, "summary": report["summary"]})
    else:
        from rich.table import Table

        table = Table(title=f"{summary['grasps']} grasps", show_header=True)
        table.add_column("metric")
        table.add_column("value", justify="right")
        for key, value in headline(report["summary"]).items():
            table.add_row(key, "-" if value is None else f"{value:.4g}")
        Console().print(table)
    print(f"wrote {', '.join(str(p) for p in written)}", file=sys.stderr)
