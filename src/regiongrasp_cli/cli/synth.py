"""`regiongrasp synth`: synthesise a grasp dataset on library objects or your meshes (sharded, resumable)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import err_console, guarded, print_json
from regiongrasp_cli.cli._progress import Quiet, progress_bars


@guarded
def synth(
    *,
    out: Annotated[Path, typer.Option("--out", "-o", help="Dataset folder (created; rerun the same command to resume).")],
    split: Annotated[Optional[str], typer.Option("--split", help="Object library split: train, val, test or ood [default: train].", show_default=False)] = None,
    mesh_dir: Annotated[Optional[Path], typer.Option("--mesh-dir", metavar="DIR", help="Synthesise on your own meshes instead of the library's: each mesh file in DIR (OBJ, PLY, STL, OFF, GLB, GLTF) is one object named by its file stem, made a closed solid as library objects are and copied into the dataset (meshes/, listed in the manifest). A file that is not a usable mesh stops the run before anything is written, naming it. Not with --split.", show_default=False)] = None,
    units: Annotated[Optional[str], typer.Option("--units", help="With --mesh-dir: units of the mesh files, m, cm or mm [default: m].", show_default=False)] = None,
    objects: Annotated[int, typer.Option("--objects", "-k", help="Use the first K objects of the split, or of --mesh-dir's meshes by file name (0 = all).")] = 0,
    families: Annotated[Optional[str], typer.Option("--families", help="Only the objects of these library families (comma-separated, e.g. mug,hammer) among the first K; objects keep their own seeds, so a run on fewer families makes the same grasps for the objects it has.", show_default=False)] = None,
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
    more_regions: Annotated[Optional[Path], typer.Option("--more-regions", metavar="SRC", help="Instead: grasps on new thumb regions for the objects of synth folder SRC that have fewer than --regions distinct regions, one grasp a region, with SRC's own synthesis settings; written to --out as a synth folder of its own (assemble it, then `regiongrasp merge` it with SRC's dataset). Not with the options that pick objects or change the synthesis.", show_default=False)] = None,
    regions: Annotated[int, typer.Option("--regions", help="With --more-regions: distinct thumb regions wanted per object.")] = 20,
    threads: Annotated[int, typer.Option("--threads", help="Torch threads.")] = 1,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout.")] = False,
    quiet: Quiet = False,
) -> None:
    """Optimise hands onto library objects (or your own meshes, --mesh-dir) with the thumb on
    many target regions per object, keep those passing every acceptance filter, and write the
    dataset (manifest.json + shard-*.npz). A killed run resumes where it stopped when rerun
    with the same options."""
    from regiongrasp_cli.synth.job import SynthJob, plan_job, run_job, summary_json

    command = "regiongrasp " + " ".join(sys.argv[1:]) if sys.argv else "regiongrasp synth"
    if more_regions is not None:
        given = {"--split": split is not None, "--mesh-dir": mesh_dir is not None, "--units": units is not None,
                 "--objects": objects != 0, "--families": families is not None, "--grasps-per-object": grasps_per_object != 40,
                 "--seed": seed != 0, "--batch-size": batch_size != 32, "--steps": steps is not None,
                 "--targets": targets_per_object != 32, "--max-candidates-factor": max_candidates_factor != 4,
                 "--give-up-after": give_up_after != 0, "--poses": poses != 0, "--betas-std": betas_std != 0.0}
        clash = [name for name, g in given.items() if g]
        if clash:
            from regiongrasp_cli.errors import InputError

            raise InputError(f"{clash[0]} does not go with --more-regions (the objects and settings are SRC's)")
        summary = _more_regions(more_regions, out, regions, shard, threads, command, quiet)
    else:
        plan = plan_job(SynthJob(
            out=out, split=split, objects=objects, grasps_per_object=grasps_per_object, shard=shard, seed=seed,
            batch_size=batch_size, steps=steps, targets_per_object=targets_per_object,
            max_candidates_factor=max_candidates_factor, give_up_after=give_up_after, betas_std=betas_std, poses=poses,
            threads=threads, mesh_dir=mesh_dir, units=units,
            families=tuple(f.strip() for f in families.split(",") if f.strip()) if families is not None else (),
            command=command,
        ))
        with progress_bars(quiet) as bars:
            summary = run_job(plan, progress=_object_bar(bars, f"synth shard {shard}") if bars else None)
    console = err_console()
    if json_out:
        print_json(summary_json(summary))
        return
    console.print(f"{summary.accepted} accepted grasps from {summary.candidates} candidates on {summary.objects} objects "
                  f"({summary.done_before} done before), {summary.grasps_per_second:.2f} accepted/s of synthesis time")
    for name, r in summary.rates.items():
        console.print(f"  {name:8s} passed {r['passed']:6d} of {r['reached']:6d} reaching it "
                      f"({100 * r['rate_of_reached']:5.1f}%), {100 * r['rate_of_all']:5.1f}% of all")
    typer.echo(str(summary.out))


def _more_regions(src: Path, out: Path, regions: int, shard: str, threads: int, command: str, quiet: bool):
    """`--more-regions`: `synth.regions.run_new_regions` with the command's progress bar."""
    import torch

    from regiongrasp_cli.limits import check_threads
    from regiongrasp_cli.synth.regions import run_new_regions
    from regiongrasp_cli.synth.run import parse_shard

    part = parse_shard(shard)
    check_threads(threads)
    torch.set_num_threads(threads)
    with progress_bars(quiet) as bars:
        return run_new_regions(src, out, regions, part, command,
                               progress=_object_bar(bars, f"more regions, shard {shard}") if bars else None)


def _object_bar(bars, label: str):
    """synth's progress events (`synth.run.run_synth`) as one bar over the shard's objects;
    objects finished by an earlier run leave the total, so the ETA is of the work left."""
    state = {"done": 0, "total": None, "accepted": 0, "resumed": 0}

    def show(note: str) -> None:
        resumed = f", {state['resumed']} done before" if state["resumed"] else ""
        bars(label, state["done"], state["total"], f"{state['accepted']} accepted{resumed}; {note}")

    def progress(event: str, **kw) -> None:
        if event == "prepare":  # a mesh folder's meshes made solids first
            bars("preparing meshes", kw["done"], kw["total"])
            return
        if state["total"] is None:
            state["total"] = kw.get("total")
        if event == "object_start":
            show(f"{kw['object_id']} ...")
        elif event == "batch":
            show(f"{kw['object_id']}: {kw['accepted']} of {kw['tried']} tried")
        elif event == "object_done":
            state["accepted"] += kw["accepted"]
            if kw["skipped"]:
                state["resumed"] += 1
                state["total"] -= 1
            else:
                state["done"] += 1
            show(f"{kw['object_id']} done")

    return progress
