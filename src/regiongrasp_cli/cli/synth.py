"""`regiongrasp synth`: synthesise a grasp dataset on library objects (sharded, resumable)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import err_console, guarded, print_json, require_positive


@guarded
def synth(
    *,
    out: Annotated[Path, typer.Option("--out", "-o", help="Dataset folder (created; rerun the same command to resume).")],
    split: Annotated[str, typer.Option("--split", help="Object split: train, val, test or ood.")] = "train",
    objects: Annotated[int, typer.Option("--objects", "-k", help="Use the first K objects of the split (0 = all).")] = 0,
    grasps_per_object: Annotated[int, typer.Option("--grasps-per-object", "-m", help="Accepted grasps wanted per object.")] = 40,
    shard: Annotated[str, typer.Option("--shard", help="Work on shard i of n ('i/n'): objects i, i+n, i+2n, ...")] = "0/1",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the whole run (each object's randomness derives from it).")] = 0,
    batch_size: Annotated[int, typer.Option("--batch-size", help="Hands optimised together.")] = 32,
    steps: Annotated[Optional[int], typer.Option("--steps", help="Optimiser steps per batch [default: optim.steps in configs/fitting.toml].", show_default=False)] = None,
    targets_per_object: Annotated[int, typer.Option("--targets", help="Distinct thumb target points per object.")] = 32,
    max_candidates_factor: Annotated[int, typer.Option("--max-candidates-factor", help="Give up on an object after this many candidates per wanted grasp.")] = 4,
    betas_std: Annotated[float, typer.Option("--betas-std", help="Hand shape variation: std of each shape coefficient drawn per candidate (0 = the template hand).")] = 0.0,
    threads: Annotated[int, typer.Option("--threads", help="Torch threads.")] = 1,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout.")] = False,
) -> None:
    """Optimise hands onto library objects with the thumb on many target regions per object,
    keep those passing every acceptance filter, and write the dataset (manifest.json +
    shard-*.npz). A killed run resumes where it stopped when rerun with the same options."""
    from regiongrasp_cli.errors import InputError

    require_positive(grasps_per_object, "--grasps-per-object")
    require_positive(batch_size, "--batch-size")
    if steps is not None:
        require_positive(steps, "--steps")
    require_positive(targets_per_object, "--targets")
    require_positive(max_candidates_factor, "--max-candidates-factor")
    require_positive(threads, "--threads")
    if objects < 0:
        raise InputError(f"--objects must be 0 (all) or positive, got {objects}")
    if seed < 0:
        raise InputError(f"--seed must be non-negative, got {seed}")
    if not betas_std >= 0:
        raise InputError(f"--betas-std must be non-negative, got {betas_std}")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")

    from regiongrasp_cli.synth.run import parse_shard

    shard_ix = parse_shard(shard)

    import torch

    from regiongrasp_cli import __version__
    from regiongrasp_cli.fitting.optimise import OptimConfig
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.synth.run import run_synth
    from regiongrasp_cli.synth.synthesise import SynthConfig

    torch.set_num_threads(threads)
    ids = library.object_ids(split)
    if objects:
        if objects > len(ids):
            raise InputError(f"--objects {objects}: split {split!r} has only {len(ids)} objects")
        ids = ids[:objects]
    optim = OptimConfig() if steps is None else OptimConfig(steps=steps)
    config = SynthConfig(
        grasps_per_object=grasps_per_object, targets_per_object=targets_per_object, batch_size=batch_size,
        max_candidates_factor=max_candidates_factor, seed=seed, optim=optim, betas_std=betas_std,
    )
    made = {"command": "regiongrasp " + " ".join(sys.argv[1:]) if sys.argv else "regiongrasp synth",
            "split": split, "objects": ids, "seed": seed, "version": __version__,
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    console = err_console()
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), TextColumn("{task.fields[info]}"), console=console, transient=False) as bar:
        task = bar.add_task(f"synth {split} shard {shard}", total=len(ids[shard_ix[0]::shard_ix[1]]), info="")
        totals = {"accepted": 0}

        def progress(event, **kw):
            if event == "batch":
                bar.update(task, info=f"{kw['object_id']}: {kw['accepted']} accepted of {kw['tried']} tried")
            elif event == "object_done":
                totals["accepted"] += kw["accepted"]
                bar.update(task, advance=1, info=f"{totals['accepted']} accepted" + (" (resumed)" if kw["skipped"] else ""))

        summary = run_synth(out, ids, library.object_geometry, config, shard=shard_ix, made=made, progress=progress)

    if json_out:
        print_json({"out": summary.out, "objects": summary.objects, "done_before": summary.done_before,
                    "accepted": summary.accepted, "candidates": summary.candidates,
                    "grasps_per_second": summary.grasps_per_second, "seconds": summary.seconds,
                    "acceptance": summary.rates})
        return
    console.print(f"{summary.accepted} accepted grasps from {summary.candidates} candidates on {summary.objects} objects "
                  f"({summary.done_before} done before), {summary.grasps_per_second:.2f} accepted/s of synthesis time")
    for name, r in summary.rates.items():
        console.print(f"  {name:8s} passed {r['passed']:6d} of {r['reached']:6d} reaching it "
                      f"({100 * r['rate_of_reached']:5.1f}%), {100 * r['rate_of_all']:5.1f}% of all")
    typer.echo(str(summary.out))
