"""`regiongrasp synth`: synthesise a grasp dataset on library objects (sharded, resumable)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import err_console, guarded, print_json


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
    give_up_after: Annotated[int, typer.Option("--give-up-after", help="Stop an object that has no accepted grasp after this many candidates (0 = never; --max-candidates-factor still applies).")] = 0,
    poses: Annotated[int, typer.Option("--poses", help="Synthesise on each object in P seeded resting poses (ids <id>@p0..p<P-1>, lying objects); 0 = the objects as modelled.")] = 0,
    betas_std: Annotated[float, typer.Option("--betas-std", help="Hand shape variation: std of each shape coefficient drawn per candidate (0 = the template hand).")] = 0.0,
    threads: Annotated[int, typer.Option("--threads", help="Torch threads.")] = 1,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout.")] = False,
) -> None:
    """Optimise hands onto library objects with the thumb on many target regions per object,
    keep those passing every acceptance filter, and write the dataset (manifest.json +
    shard-*.npz). A killed run resumes where it stopped when rerun with the same options."""
    from regiongrasp_cli.synth.job import SynthJob, plan_job, run_job, summary_json

    plan = plan_job(SynthJob(
        out=out, split=split, objects=objects, grasps_per_object=grasps_per_object, shard=shard, seed=seed,
        batch_size=batch_size, steps=steps, targets_per_object=targets_per_object,
        max_candidates_factor=max_candidates_factor, give_up_after=give_up_after, betas_std=betas_std, poses=poses, threads=threads,
        command="regiongrasp " + " ".join(sys.argv[1:]) if sys.argv else "regiongrasp synth",
    ))
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    console = err_console()
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), TextColumn("{task.fields[info]}"), console=console, transient=False) as bar:
        task = bar.add_task(f"synth {split} shard {shard}", total=len(plan.shard_objects), info="")
        totals = {"accepted": 0}

        def progress(event, **kw):
            if event == "batch":
                bar.update(task, info=f"{kw['object_id']}: {kw['accepted']} accepted of {kw['tried']} tried")
            elif event == "object_done":
                totals["accepted"] += kw["accepted"]
                bar.update(task, advance=1, info=f"{totals['accepted']} accepted" + (" (resumed)" if kw["skipped"] else ""))

        summary = run_job(plan, progress=progress)

    if json_out:
        print_json(summary_json(summary))
        return
    console.print(f"{summary.accepted} accepted grasps from {summary.candidates} candidates on {summary.objects} objects "
                  f"({summary.done_before} done before), {summary.grasps_per_second:.2f} accepted/s of synthesis time")
    for name, r in summary.rates.items():
        console.print(f"  {name:8s} passed {r['passed']:6d} of {r['reached']:6d} reaching it "
                      f"({100 * r['rate_of_reached']:5.1f}%), {100 * r['rate_of_all']:5.1f}% of all")
    typer.echo(str(summary.out))
