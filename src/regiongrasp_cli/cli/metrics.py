"""`regiongrasp metrics`: score generated grasps (the paper's metrics and more), write a report."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json, set_torch_threads
from regiongrasp_cli.cli._progress import Quiet, progress_bars


@guarded
def metrics(
    outdirs: Annotated[Optional[list[Path]], typer.Argument(help="Output folder(s) of `regiongrasp generate` (grasps.npz, object.obj, grasps.json), folders holding such folders, or grasp dataset folders (manifest.json of `regiongrasp synth`: measured on their library objects). Not with --benchmark.", show_default=False)] = None,
    *,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Folder for report.json / report.md (default: OUTDIR when there is one). With --benchmark: a new folder that keeps the per-run outputs (generate folders and a report per row, table.md, benchmark.json); by default they are removed.")] = None,
    workers: Annotated[Optional[int], typer.Option("--workers", "-w", help="Parallel processes (1: run in this process) [default: 1; with --benchmark: the cores, at most 4].", show_default=False)] = None,
    simulate: Annotated[bool, typer.Option("--sim/--no-sim", help="Run the pybullet displacement test.")] = True,
    grip: Annotated[bool, typer.Option("--grip/--no-grip", help="Run the grip test (articulated squeezing hand, gravity from six directions; about 0.15 s a grasp, 0.3 s for one that holds). Force closure is computed either way.")] = True,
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
    rotations: Annotated[Optional[int], typer.Option("--rotations", metavar="K", help="--benchmark: also K random rotations of each object (uniform, seeded), the same regions turned with it: each row gets a twin 'NAME, rotated xK' of their grasps beside it [default: 0].", show_default=False)] = None,
    quiet: Quiet = False,
) -> None:
    """Score grasps: CR, region contact, contact area, finger contact, interpenetration volume and
    depth, simulated displacement, force closure (Ferrari-Canny epsilon), the grip test, joint limits; per run CCA/IV, GDR, DivDist, cluster entropy.
    Writes report.json (every value) and report.md (tables, histograms); on one `generate`
    folder, in place, also each grasp's metrics in grasps.json and viewer.html: the full report
    replacing the quick one of `generate`.

    `--benchmark SPLIT` generates on a split of the object library instead and prints one
    table row per weights, its refined grasps with --refine, and baseline (and the ground truth
    with --gt)."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.experiments.score import check_scoring_options

    check_scoring_options(workers, gravity_axis, seed)
    given = {"--objects": objects, "--regions": regions, "--samples": samples, "--weights": weights,
             "--baseline": baseline, "--refine": refine or None, "--refine-steps": refine_steps,
             "--oversample": oversample, "--rotations": rotations}
    if benchmark is not None:
        if outdirs:
            raise InputError("--benchmark generates its own grasps: give no OUTDIR")
        from regiongrasp_cli.experiments.benchmark import benchmark_options

        options = benchmark_options(benchmark, objects=objects, regions=regions, samples=samples, weights=weights,
                                    baselines=baseline, refine=refine, refine_steps=refine_steps,
                                    ground_truth=ground_truth, workers=workers, seed=seed or 0, oversample=oversample,
                                    rotations=rotations,
                                    simulate=simulate, grip=grip, strict=strict, gravity_axis=gravity_axis)
        # One torch thread, as generate: with torch's default threads the test benchmark's
        # sampling and refinement took 308 and 289 s on the busy 2 cores (v4), with one
        # thread 29 and 24 s (v5, OMP_NUM_THREADS=1).
        set_torch_threads(1)
        _benchmark(options, out=out, json_out=json_out, quiet=quiet)
        return
    for name, value in given.items():
        if value is not None:
            raise InputError(f"{name} goes with --benchmark SPLIT")
    if not outdirs:
        raise InputError("give OUTDIR (a generate output or grasp dataset folder) or --benchmark SPLIT")
    _score(outdirs, out=out, workers=1 if workers is None else workers, simulate=simulate, grip=grip, strict=strict,
           gravity_axis=gravity_axis, ground_truth=ground_truth, cloud_only=cloud_only, seed=seed, json_out=json_out,
           quiet=quiet)


def _score(outdirs, *, json_out, quiet, **options) -> None:
    """Score run folders and grasp datasets into one report (experiments.score.score_folders), then the headline."""
    from regiongrasp_cli.experiments.score import score_folders

    with progress_bars(quiet) as bars:
        result = score_folders(outdirs, progress=bars.stage("scoring grasps"), **options)
    summary = {"grasps": result.report["summary"]["num_grasps"], **result.headline,
               "report": [str(p) for p in result.written]}
    if json_out:
        print_json({"headline": summary, "summary": result.report["summary"]})
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"{summary['grasps']} grasps", show_header=True)
        table.add_column("metric")
        table.add_column("value", justify="right")
        for key, value in result.headline.items():
            table.add_row(key, "-" if value is None else f"{value:.4g}")
        Console().print(table)
    print(f"wrote {', '.join(str(p) for p in result.written)}", file=sys.stderr)


def _benchmark(options, *, out, json_out, quiet) -> None:
    """`--benchmark SPLIT`: one library call (experiments.benchmark_run.run_benchmark), then the table."""
    from regiongrasp_cli.experiments.benchmark_run import run_benchmark
    from regiongrasp_cli.experiments.benchmark_table import result_json, table_markdown, timing_line

    with progress_bars(quiet) as bars:
        result = run_benchmark(options, out=out, progress=bars if bars else None)
    if json_out:
        print_json(result_json(result))
    else:
        print(table_markdown(result))
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    print(timing_line(result, out), file=sys.stderr)
