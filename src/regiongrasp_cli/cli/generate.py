"""`regiongrasp generate`: grasps for meshes and regions with the bundled (or given) weights."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, parse_vector, print_json
from regiongrasp_cli.cli._progress import Quiet, progress_bars


def _centres_from_csv(path: Path) -> list[tuple[float, float, float]]:
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.grasps.batch import read_lines

    centres = []
    for i, line in enumerate(read_lines(path, "--centers-csv"), 1):
        if i == 1 and any(c.isalpha() for c in line.replace("e", "").replace("E", "")):
            continue  # a header row such as x,y,z
        try:
            centres.append(parse_vector(line, f"--centers-csv line {i}"))
        except InputError as exc:
            raise InputError(f"{path.name}: {exc}") from None
    if not centres:
        raise InputError(f"--centers-csv {path} holds no centres")
    return centres


def _metrics_choice(metrics: str | None, no_metrics: bool) -> str | None:
    """--metrics, with --no-metrics as --metrics none."""
    from regiongrasp_cli.errors import InputError

    if no_metrics:
        if metrics not in (None, "none"):
            raise InputError(f"--no-metrics is --metrics none; it cannot go with --metrics {metrics}")
        return "none"
    return metrics


@guarded
def generate(
    meshes: Annotated[Optional[list[Path]], typer.Argument(help="Object meshes (OBJ, PLY, STL, OFF, GLB, GLTF; PLY point clouds too).", show_default=False)] = None,
    *,
    center: Annotated[Optional[list[str]], typer.Option("--center", "-c", help="Region centre 'x,y,z' in mesh coordinates and units; repeat for several.")] = None,
    point_index: Annotated[Optional[list[int]], typer.Option("--point-index", "-p", help="Region centre as a vertex index of the mesh; repeat for several.")] = None,
    centers_csv: Annotated[Optional[Path], typer.Option("--centers-csv", help="CSV of centres, one 'x,y,z' a line (a header line is skipped).")] = None,
    mesh_list: Annotated[Optional[Path], typer.Option("--mesh-list", help="Text file of mesh paths, one a line (relative to the file).")] = None,
    num_grasps: Annotated[int, typer.Option("--num-grasps", "-n", help="Grasps to sample per mesh and region.")] = 20,
    region_size: Annotated[int, typer.Option("--region-size", "-r", help="Patches (of 128) in the region.")] = 16,
    seed: Annotated[int, typer.Option("--seed", help="Seed of resampling and latent sampling.")] = 0,
    units: Annotated[str, typer.Option("--units", help="Units of the mesh files: m, cm or mm.")] = "m",
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default: MESH_STEM-grasps, or grasps-out for several runs).")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace existing output folders.")] = False,
    weights: Annotated[Optional[Path], typer.Option("--weights", help="Model weights (.safetensors); default: the bundled ones.")] = None,
    hand: Annotated[str, typer.Option("--hand", help="Hand model: open (bundled) or mano (needs --mano-model). With weights trained for the open hand (the bundled ones), mano samples the open hand and fits MANO to each grasp; grasps.json gives each fit's error in mm (mano_fit).")] = "open",
    mano_model: Annotated[Optional[Path], typer.Option("--mano-model", help="Path to MANO_RIGHT.pkl (or set REGIONGRASP_MANO_MODEL).")] = None,
    device: Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")] = "auto",
    threads: Annotated[int, typer.Option("--threads", help="CPU threads for PyTorch. One is the default: the batches are small, and with more, PyTorch's threads wait on each other on a busy machine (README, Speed).")] = 1,
    metrics: Annotated[Optional[str], typer.Option("--metrics", metavar="quick|full|none", help="The metrics report (report.json/.md, and each grasp's metrics in grasps.json). quick [the default]: CR, strict region contact, joint limits, DivDist and cluster entropy (the same values as the full report's); the report names what it left out and the command that adds it, `regiongrasp metrics OUTDIR`, which writes the full report in place. full: also contact area, in contact, fingers in contact, depth, IV, CCA/IV, the pybullet displacement test GD, force closure and the grip test (slower: README, Speed). none: no report. With --top-k the default is full (the ranking has measured the full set anyway).", show_default=False)] = None,
    no_metrics: Annotated[bool, typer.Option("--no-metrics", help="The same as --metrics none.")] = False,
    simulate: Annotated[Optional[bool], typer.Option("--simulate/--no-simulate", help="Whether the full metrics (--metrics full, and --top-k's ranking) include the pybullet displacement test [default: they do]. The quick report never simulates, so --simulate without --metrics full or --top-k is refused.", show_default=False)] = None,
    grip: Annotated[Optional[bool], typer.Option("--grip/--no-grip", help="Whether the full metrics (--metrics full, and --top-k's ranking) include the grip test: the articulated hand squeezes, gravity from six directions (about 0.15 s a grasp, 0.3 s for one that holds) [default: they do]. Force closure is computed either way. Refused without --metrics full or --top-k, as --simulate.", show_default=False)] = None,
    refine: Annotated[bool, typer.Option("--refine", help="Refine each sampled hand with a short physics-aware optimisation: hands deeper inside the object than a tolerance are first moved out along its surface normal (translation only), then Adam steps on the synthesiser's energy (penetration out, finger pads and every hand segment within reach pulled onto the surface, thumb pulp held on its nearest region point, sampled pose as prior, joint limits). A hand keeps its sampled pose when no step lowers its energy. The report gives the metrics before and after. Settings: src/regiongrasp_cli/configs/refine.toml.")] = False,
    hold: Annotated[bool, typer.Option("--hold", help="Keep grasps that hold: the candidates that pass the screen are grip-tested in the order drawn (the articulated hand squeezes, gravity from six directions; 0.05 s for a grasp that drops, 0.2 s for one that holds), and the first N that hold are kept, ahead of any that did not (a warning says when fewer held; grasps.json's screen.grip counts them). Decodes --oversample x N candidates, 32 unless given, in rounds of 8 x N: the object as given, then turned (as the screen's further rounds). Slower: a region takes seconds, up to tens of them on shapes where few hold. Needs a triangle mesh.")] = False,
    refine_steps: Annotated[Optional[int], typer.Option("--refine-steps", help="Adam steps of --refine (0: refine nothing, no push-out either) [default: steps in configs/refine.toml].", show_default=False)] = None,
    top_k: Annotated[Optional[int], typer.Option("--top-k", help="Sample -n grasps, keep the best K (1..N) by the quality score (its formula: src/regiongrasp_cli/metrics/README.md), numbered 0..K-1 in rank order, each with its score and sample_index. All N are measured with the full metrics whatever --metrics says (also with --no-metrics); with --no-grip the score has no grip term.", show_default=False)] = None,
    oversample: Annotated[Optional[int], typer.Option("--oversample", metavar="M", help="Decode M x N latent samples and keep, in the order drawn, the first N that pass a quick check on the resampled cloud (the thumb pulp on the region and touching the surface, no hand point the model was trained on sunk deep, few cloud points inside the hand, contacts on opposite sides, the contacts in force closure; limits in src/regiongrasp_cli/configs/screen.toml), those with a high force-closure epsilon and shallow first; short of N, further rounds of M x N are drawn and screened (redraws in screen.toml), then the closest failures fill up and a warning says so. 1: the network's samples unscreened (their joints projected into the hand's limits, as always). grasps.json's `screen` says how many passed. [default: oversample in configs/screen.toml]", show_default=False)] = None,
    reach_cm: Annotated[Optional[float], typer.Option("--reach-cm", metavar="CM", help="On an object larger than a hand, resample only the surface within CM of the region's centre, so the model sees (and its frame centres on) the part a hand at the region can reach; an object within CM of the centre everywhere is used whole. 0: always the whole object. grasps.json's region.points_within_m says which was used. [default: 15]", show_default=False)] = None,
    preview: Annotated[bool, typer.Option("--preview", help="Also draw a PNG contact sheet of the grasps (sheet.png).")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print a summary of every run as JSON on stdout.")] = False,
    quiet: Quiet = False,
) -> None:
    """Sample hand grasps whose thumb touches the region around each centre, and write them
    per mesh and region: grasps.json/.npz, one OBJ per hand, object.obj, region.ply, scene.glb,
    viewer.html (open it in any browser), and the metrics report (report.json/.md): by default
    the quick one, whose missing values (contact, IV, GD) `regiongrasp metrics OUTDIR` adds in place."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.grasps.batch import NO_REGION, BatchOptions, mesh_paths, run_batch
    from regiongrasp_cli.grasps.generate import RegionRequest

    options = BatchOptions(
        num_grasps=num_grasps, region_size=region_size, seed=seed, units=units, out=out, overwrite=overwrite,
        weights=weights, hand=hand, mano_model=mano_model, device=device, threads=threads,
        metrics=_metrics_choice(metrics, no_metrics), simulate=simulate, grip=grip, refine=refine, hold=hold, refine_steps=refine_steps,
        top_k=top_k, oversample=oversample, reach_cm=reach_cm, preview=preview, command=shlex.join(["regiongrasp", *sys.argv[1:]]),
    )
    options.check()  # every option before any file is read
    paths = mesh_paths(meshes or [], mesh_list)
    regions = [RegionRequest(center=parse_vector(c, "--center")) for c in (center or [])]
    regions += [RegionRequest(point_index=i) for i in (point_index or [])]
    if centers_csv is not None:
        regions += [RegionRequest(center=c) for c in _centres_from_csv(centers_csv)]
    if not regions:
        raise InputError(NO_REGION)

    def written(row: dict) -> None:  # (above the bars while they show: rich redirects stderr)
        typer.echo(f"wrote {row['out']} ({row['num_grasps']} grasps, {row['region']})", err=True)

    with progress_bars(quiet) as bars:
        rows = run_batch(options, paths, regions, on_written=written, progress=bars if bars else None)
    if json_out:
        print_json({"runs": rows})
