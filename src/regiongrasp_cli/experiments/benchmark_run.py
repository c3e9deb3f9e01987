"""`run_benchmark`: generate, score and tabulate a benchmark (protocol: `experiments.benchmark`),
its per-run outputs written to a temporary folder and published all at once."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.experiments.benchmark import BenchmarkOptions, BenchmarkResult


def _cpu_seconds() -> float:
    """CPU time (user + system) of this process and its finished children (the workers)."""
    try:
        import resource
    except ImportError:  # not on Windows: this process only
        return time.process_time()
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_benchmark(
    options: BenchmarkOptions,
    out: str | Path | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> BenchmarkResult:
    """Generate, score and tabulate (see `experiments.benchmark`).

    out: a new folder for the per-run outputs (generate folders per row, each row's
    report.json / report.md, table.md and benchmark.json), published all at once at the end;
    None keeps them in a temporary folder that is removed. progress(stage, done, total) with
    stage "generating" (runs) or "scoring" (grasps).
    """
    from regiongrasp_cli.experiments.benchmark_generate import generate_rows, load_samplers, row_specs, split_objects
    from regiongrasp_cli.experiments.benchmark_score import ground_truth_folders, score_rows, table_rows
    from regiongrasp_cli.experiments.benchmark_table import result_json, table_markdown
    from regiongrasp_cli.grasps.generate import refiner
    from regiongrasp_cli.rundir.write import check_output_dir
    from regiongrasp_cli.metrics.shapes import warn_once_about_parts
    from regiongrasp_cli.outputs import default_mode

    options.check()
    start, cpu_start = time.perf_counter(), _cpu_seconds()
    if out is not None:
        out = check_output_dir(out, overwrite=False)
    object_ids = list(options.object_ids) if options.object_ids else split_objects(options.split, options.num_objects)
    metrics = replace(options.metrics, seed=options.seed)
    weights, samplers = load_samplers(options)
    refiners = [refiner(s, options.refine) for s in samplers] if options.refine is not None else []
    specs = row_specs(options, weights, refine=bool(refiners))

    parent = (out.resolve().parent if out is not None else None)
    work = Path(tempfile.mkdtemp(prefix=".benchmark.", suffix=".partial", dir=parent))
    try:
        os.chmod(work, default_mode(directory=True))
        for spec in specs:
            (work / spec.name).mkdir()
        # 1. Generate.
        generated = generate_rows(options, object_ids, samplers, refiners, specs, work, progress)
        seconds = {"generate": generated.seconds}
        if refiners:
            seconds["refine"] = generated.refine_s  # of "generate"
        # 2. The ground truth of the same objects.
        notes = [n for n in [warn_once_about_parts(metrics)] if n]
        gt_folders = ground_truth_folders(options, object_ids, work, notes)
        # 3. Score everything in one pass (one pool of workers).
        by_row, seconds["score"] = score_rows(generated.folders, gt_folders, metrics, options.workers, progress)
        # 4. Reports and the table.
        rows = table_rows(options, specs, by_row, weights, metrics, notes, work if out is not None else None)
        seconds["total"] = time.perf_counter() - start
        seconds["cpu"] = _cpu_seconds() - cpu_start
        if generated.network_s:
            seconds["network_per_region_median"] = float(np.median(generated.network_s))
        settings = {"objects": len(object_ids), "regions": options.regions, "samples": options.samples,
                    "region_size": options.region_size, "seed": options.seed, "workers": options.workers,
                    "baselines": list(options.baselines), "weights": [str(w) for w in weights],
                    "refine_steps": None if options.refine is None else options.refine.steps,
                    "oversample": options.oversample, "rotations": options.rotations,
                    "ground_truth": None if options.ground_truth is None else str(options.ground_truth),
                    "simulate": metrics.simulate, "grip": metrics.grip, "strict": metrics.strict, "gravity_axis": metrics.sim.gravity_axis}
        result = BenchmarkResult(options.split, tuple(object_ids), generated.regions, tuple(rows), settings, seconds,
                                 tuple(notes))
        if out is not None:
            import json

            (work / "table.md").write_text(table_markdown(result) + "\n")
            (work / "benchmark.json").write_text(json.dumps(result_json(result), indent=1) + "\n")
            if out.exists():  # an existing empty folder (check_output_dir refused a full one)
                out.rmdir()
            work.rename(out)
            work = None
        return result
    finally:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)
