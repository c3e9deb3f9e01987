"""`regiongrasp metrics`: score generated grasps (the paper's metrics and more), write a report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json, set_torch_threads


@guarded
def metrics(
    outdirs: Annotated[Optional[list[Path]], typer.Argument(help="Output folder(s) of `regiongrasp generate` (grasps.npz, object.obj, grasps.json), folders holding such folders, or grasp dataset folders (manifest.json of `regiongrasp synth`: measured on their library objects). Not with --benchmark.", show_default=False)] = None,
    *,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Folder for report.json / report.md (default: OUTDIR when there is one). With --benchmark: a new folder that keeps the per-run outputs (generate folders and a report per row, table.md, benchmark.json); by default they are removed.")] = None,
    workers: Annotated[Optional[int], typer.Option("--workers", "-w", help="Parallel processes (1: run in this process) [default: 1; with --benchmark: the cores, at most 4].", show_default=False)] = None,
    simulate: Annotated[bool, typer.Option("--sim/--no-sim", help="Run the pybullet displacement test.")] = True,
    strict: Annotated[bool, typer.Option("--strict", help="Also the six-direction 1.7 s stability test (about 10x the time).")] = False,
    gravity_axis: Annotated[str, typer.Option("--gravity-axis", help="Gravity direction in the object frame: -z, +z, -y, +y, -x or +x.")] = "-z",
    ground_truth: Annotated[Optional[list[Path]], typer.Option("--ground-truth", "--gt", help="Ground-truth grasps: run folder(s) in the same format or a grasp dataset folder (e.g. data/synth-test-v0); gives GDR. With --benchmark: one grasp dataset folder, whose grasps on the benchmark's objects make the ground-truth row.")] = None,
    cloud_only: Annotated[bool, typer.Option("--cloud-only", help="Accept point-cloud objects: CR and diversity only.")] = False,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Seed of the DivDist split and k-means; with --benchmark also of the sampled grasps [default: 0; for one generate folder scored in place, its run's --seed, as generate's own report].", show_default=False)] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary (with --benchmark: the table) as JSON on stdout.")] = False,
    benchmark: Annotated[Optional[str], typer.Option("--benchmark", metavar="SPLIT", help="Generate on the first --objects objects of this object-library split (test, val or ood), --regions regions each, --samples grasps per region, score them and print a table in the layout of the paper's Table 1.", show_default=False)] = None,
    objects: Annotated[Optional[int], typer.Option("--objects", metavar="K", help="--benchmark: number of objects of the split [default: 4, a few minutes on 2 cores; 18 covers every family of the test split once].", show_default=False)] = None,
    regions: Annotated[Optional[int], typer.Option("--regions", metavar="R", help="--benchmark: regions per object (farthest-point spread) [default: 5].", show_default=False)] = None,
    samples: Annotated[Optional[int], typer.Option("--samples", metavar="S", help="--benchmark: grasps per object and region [default: 20].", show_default=False)] = None,
    weights: Annotated[Optional[list[Path]], typer.Option("--weights", metavar="PATH", help="--benchmark: weights to score, one row each (repeat the option) [default: the bundled weights].", show_default=False)] = None,
    baseline: Annotated[Optional[list[str]], typer.Option("--baseline", metavar="NAME", help="--benchmark: baseline rows for each weights: no-region (the same model with the region mask removed) or none [default: no-region].", show_default=False)] = None,
    refine: Annotated[bool, typer.Option("--refine", help="--benchmark: also a row 'NAME, refined' after each weights' row NAME: the same sampled grasps after the refinement of `generate --refine` (paired with the raw row, grasp for grasp).")] = False,
    refine_steps: Annotated[Optional[int], typer.Option("--refine-steps", help="--refine: Adam steps of the refinement [default: steps in configs/refine.toml, as generate].", show_default=False)] = None,
    oversample: Annotated[Optional[int], typer.Option("--oversample", metavar="M", help="--benchmark: a row 'NAME, screened xM' after each weights' row: the grasps of `generate --oversample M` (M x S decoded, the first S that pass the screen kept); --refine then refines these. 1: no such row [default: generate's, oversample in configs/screen.toml].", show_default=False)] = None,
) -> None:
    """Score grasps: CR, region contact, contact area, finger contact, interpenetration volume and
    depth, simulated displacement, joint limits; per run CCA/IV, GDR, DivDist, cluster entropy.
    Writes report.json (every value) and report.md (tables, histograms); on one `generate`
    folder, in place, also each grasp's metrics in grasps.json and viewer.html: the full report
    replacing the quick one of `generate`.

    `--benchmark SPLIT` generates on a split of the object library instead and prints one
    table row per weights, its refined grasps with --refine, and baseline (and the ground truth
    with --gt)."""
    from regiongrasp_cli.errors import InputError

    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    from regiongrasp_cli.physics.simulate import GRAVITY_DIRECTIONS

    if gravity_axis not in GRAVITY_DIRECTIONS:
        raise InputError(f"--gravity-axis must be one of {', '.join(GRAVITY_DIRECTIONS)}, got {gravity_axis!r}")
    given = {"--objects": objects, "--regions": regions, "--samples": samples, "--weights": weights,
             "--baseline": baseline, "--refine": refine or None, "--refine-steps": refine_steps,
             "--oversample": oversample}
    if benchmark is not None:
        if outdirs:
            raise InputError("--benchmark generates its own grasps: give no OUTDIR")
        if refine_steps is not None and not refine:
            raise InputError("--refine-steps goes with --refine")
        # One torch thread, as generate: with torch's default threads the test benchmark's
        # sampling and refinement took 308 and 289 s on the busy 2 cores (v4), with one
        # thread 29 and 24 s (v5, OMP_NUM_THREADS=1).
        set_torch_threads(1)
        _benchmark(benchmark, objects=objects, regions=regions, samples=samples, weights=weights,
                   baseline=baseline, refine=refine, refine_steps=refine_steps, ground_truth=ground_truth, out=out, workers=workers, seed=seed or 0,
                   oversample=oversample, json_out=json_out, simulate=simulate, strict=strict, gravity_axis=gravity_axis)
        return
    for name, value in given.items():
        if value is not None:
            raise InputError(f"{name} goes with --benchmark SPLIT")
    if not outdirs:
        raise InputError("give OUTDIR (a generate output or grasp dataset folder) or --benchmark SPLIT")
    import tempfile

    with tempfile.TemporaryDirectory(prefix="regiongrasp-metrics-") as tmp:
        (Path(tmp) / "runs").mkdir()
        (Path(tmp) / "gt").mkdir()
        _score(outdirs, Path(tmp), out=out, workers=1 if workers is None else workers, simulate=simulate, strict=strict,
               gravity_axis=gravity_axis, ground_truth=ground_truth, cloud_only=cloud_only, seed=seed,
               json_out=json_out)


def _report_seed(folder: Path) -> int:
    """The seed of FOLDER/report.json (generate's: its --seed), or 0 without a readable one."""
    import json

    try:
        seed = json.loads((folder / "report.json").read_text())["settings"]["seed"]
    except (OSError, ValueError, KeyError, TypeError):
        return 0
    return seed if isinstance(seed, int) else 0


def _score(outdirs, tmp, *, out, workers, simulate, strict, gravity_axis, ground_truth, cloud_only, seed,
           json_out) -> None:
    """Score run folders (and grasp datasets, written as run folders under tmp) into one report.

    A single generate folder scored into itself (the default --out) gets what `generate` writes
    (`grasps.measure.measure_folder`): the report, each grasp's metrics in grasps.json and
    viewer.html, every file replaced atomically, report.json last. That is how the full report
    replaces generate's quick one."""
    import json
    import os
    import shlex
    import sys

    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.metrics.dataset import run_folders
    from regiongrasp_cli.physics.simulate import SimSettings

    if out is None:
        if len(outdirs) != 1:
            raise InputError("give --out for the report when scoring several folders")
        out = outdirs[0]
    if not out.is_dir():
        raise InputError(f"--out {out} is not an existing folder")
    if not os.access(out, os.W_OK):
        raise InputError(f"--out {out} is not writable")
    if ground_truth and not simulate:
        raise InputError("--ground-truth needs the simulation (GDR compares displacements); drop --no-sim")
    folders, shown = run_folders(outdirs, tmp / "runs")
    gt_folders = run_folders(ground_truth, tmp / "gt")[0] if ground_truth else []

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from regiongrasp_cli.metrics.report import headline, write_report
    from regiongrasp_cli.metrics.build import build_report
    from regiongrasp_cli.metrics.evaluate import evaluate_runs
    from regiongrasp_cli.metrics.options import MetricsOptions
    from regiongrasp_cli.metrics.shapes import warn_once_about_parts
    from regiongrasp_cli.rundir.read import load_run

    runs = [load_run(f, cloud_only=cloud_only) for f in folders]
    gt_runs = [load_run(f) for f in gt_folders]
    # One generate folder scored into itself: the report of `generate` again (its before/after
    # blocks of a --refine run, each grasp's metrics in grasps.json, viewer.html), with the seed
    # of the report it replaces unless --seed says otherwise, so a quick report becomes the
    # full one in place.
    in_place = (len(folders) == 1 and not gt_runs and folders[0] == outdirs[0] and folders[0].resolve() == out.resolve()
                and (out / "grasps.json").is_file())
    doc = json.loads((out / "grasps.json").read_text()) if in_place else {}
    in_place = isinstance(doc.get("grasps"), list) and len(doc["grasps"]) == runs[0].num_grasps
    refined = in_place and "refine" in doc
    if seed is None:
        seed = _report_seed(out) if in_place else 0
    options = MetricsOptions(simulate=simulate, strict=strict, sim=SimSettings(gravity_axis=gravity_axis),
                             seed=seed, cloud_only=cloud_only)
    notes = [n for n in [warn_once_about_parts(options)] if n]
    total = sum(r.num_grasps for r in runs) * (2 if refined else 1) + sum(r.num_grasps for r in gt_runs)
    full_command = shlex.join(["regiongrasp", "metrics", *map(str, outdirs)] + ([] if out == outdirs[0] else ["--out", str(out)]))
    err = Console(stderr=True)
    with Progress(TextColumn("scoring grasps"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True, disable=not err.is_terminal) as bar:
        task = bar.add_task("grasps", total=total)
        if in_place:
            from regiongrasp_cli.grasps.measure import measure_folder

            report = measure_folder(out, options, notes=notes, workers=workers, viewer=True, full_command=full_command,
                                    progress=lambda n: bar.advance(task, n))
        else:
            rows = evaluate_runs(runs, options, workers=workers, progress=lambda n: bar.advance(task, n))
            gd_gt = None
            if gt_runs:
                gt_options = MetricsOptions(simulate=True, sim=options.sim, seed=seed)
                gt_rows = evaluate_runs(gt_runs, gt_options, workers=workers, progress=lambda n: bar.advance(task, n))
                gd_gt = [r["gd_cm"] for r in gt_rows if r.get("gd_cm") is not None]
            report = build_report(runs, rows, options, gd_ground_truth=gd_gt, notes=notes, full_command=full_command)
            for entry in report["inputs"]:  # grasp-dataset groups were written to a temporary folder
                entry["folder"] = shown.get(entry["folder"], entry["folder"])
    if in_place:
        from regiongrasp_cli.metrics.report import HISTOGRAMS

        written = [out / n for n in ("report.json", "report.md", HISTOGRAMS, "grasps.json", "viewer.html") if (out / n).is_file()]
    else:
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


def _benchmark(split, *, objects, regions, samples, weights, baseline, refine, refine_steps, ground_truth, out,
               workers, seed, oversample, json_out, simulate, strict, gravity_axis) -> None:
    """`--benchmark SPLIT`: one library call (metrics.benchmark.run_benchmark), then the table."""
    import sys

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.metrics import benchmark as bm
    from regiongrasp_cli.metrics.options import MetricsOptions, default_workers
    from regiongrasp_cli.physics.simulate import SimSettings

    if ground_truth is not None and len(ground_truth) != 1:
        raise InputError("--benchmark takes one --gt dataset folder")
    baselines = tuple(baseline) if baseline is not None else bm.BASELINES
    if "none" in baselines:
        if len(baselines) > 1:
            raise InputError("--baseline none cannot be combined with other baselines")
        baselines = ()
    refine_config = None
    if refine:
        from regiongrasp_cli.grasps.refine import RefineConfig

        refine_config = RefineConfig() if refine_steps is None else RefineConfig(steps=refine_steps)
    options = bm.BenchmarkOptions(
        split=split,
        num_objects=bm.DEFAULT_OBJECTS if objects is None else objects,
        regions=bm.DEFAULT_REGIONS if regions is None else regions,
        samples=bm.DEFAULT_SAMPLES if samples is None else samples,
        weights=tuple(str(w) for w in weights) if weights else (None,),
        baselines=baselines,
        ground_truth=ground_truth[0] if ground_truth else None,
        seed=seed,
        workers=default_workers() if workers is None else workers,
        metrics=MetricsOptions(simulate=simulate, strict=strict, sim=SimSettings(gravity_axis=gravity_axis), seed=seed),
        refine=refine_config,
        oversample=bm.OVERSAMPLE if oversample is None else oversample,
    )
    options.check()
    err = Console(stderr=True)
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True, disable=not err.is_terminal) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done, total=total)

        result = bm.run_benchmark(options, out=out, progress=progress)
    if json_out:
        print_json(bm.result_json(result))
    else:
        print(bm.table_markdown(result))
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    s = result.seconds
    refined = f", of which refine {s['refine']:.0f} s" if "refine" in s else ""
    print(f"{len(result.object_ids)} objects x {options.regions} regions x {options.samples} samples; "
          f"{s['total']:.0f} s wall (generate {s['generate']:.0f} s{refined}, score {s['score']:.0f} s), "
          f"{s['cpu']:.0f} s CPU" + (f"; per-run outputs in {out}" if out is not None else ""), file=sys.stderr)
