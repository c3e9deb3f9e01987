"""`regiongrasp generate`: grasps for meshes and regions with the bundled (or given) weights."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, parse_vector, print_json, set_torch_threads


def _read_lines(path: Path, what: str) -> list[str]:
    from regiongrasp_cli.errors import InputError

    if not path.is_file():
        raise InputError(f"{what} file not found: {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {what} file {path}: {exc}") from None
    return [line.strip() for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def _centres_from_csv(path: Path) -> list[tuple[float, float, float]]:
    from regiongrasp_cli.errors import InputError

    centres = []
    for i, line in enumerate(_read_lines(path, "--centers-csv"), 1):
        if i == 1 and any(c.isalpha() for c in line.replace("e", "").replace("E", "")):
            continue  # a header row such as x,y,z
        try:
            centres.append(parse_vector(line, f"--centers-csv line {i}"))
        except InputError as exc:
            raise InputError(f"{path.name}: {exc}") from None
    if not centres:
        raise InputError(f"--centers-csv {path} holds no centres")
    return centres


def _metrics_tier(metrics: str | None, no_metrics: bool, simulate: bool | None, top_k: int | None) -> str:
    """The report's tier from --metrics / --no-metrics, checked against --simulate."""
    from regiongrasp_cli.errors import InputError

    if no_metrics:
        if metrics not in (None, "none"):
            raise InputError(f"--no-metrics is --metrics none; it cannot go with --metrics {metrics}")
        metrics = "none"
    tier = metrics if metrics is not None else ("full" if top_k is not None else "quick")
    if tier not in ("quick", "full", "none"):
        raise InputError(f"--metrics must be quick, full or none, got {tier!r}")
    if simulate and tier != "full" and top_k is None:
        raise InputError(f"--simulate goes with --metrics full or --top-k: the {tier} report has no simulation")
    return tier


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
    hand: Annotated[str, typer.Option("--hand", help="Hand model: open (bundled) or mano (needs --mano-model).")] = "open",
    mano_model: Annotated[Optional[Path], typer.Option("--mano-model", help="Path to MANO_RIGHT.pkl (or set REGIONGRASP_MANO_MODEL).")] = None,
    device: Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")] = "auto",
    threads: Annotated[int, typer.Option("--threads", help="CPU threads for PyTorch. One is the default: the batches are small, and with more, PyTorch's threads wait on each other on a busy machine (README, Speed).")] = 1,
    metrics: Annotated[Optional[str], typer.Option("--metrics", metavar="quick|full|none", help="The metrics report (report.json/.md, and each grasp's metrics in grasps.json). quick [the default]: CR, strict region contact, joint limits, DivDist and cluster entropy (the same values as the full report's); the report names what it left out and the command that adds it, `regiongrasp metrics OUTDIR`, which writes the full report in place. full: also contact area, in contact, fingers in contact, depth, IV, CCA/IV and the pybullet displacement test GD (slower: README, Speed). none: no report. With --top-k the default is full (the ranking has measured the full set anyway).", show_default=False)] = None,
    no_metrics: Annotated[bool, typer.Option("--no-metrics", help="The same as --metrics none.")] = False,
    simulate: Annotated[Optional[bool], typer.Option("--simulate/--no-simulate", help="Whether the full metrics (--metrics full, and --top-k's ranking) include the pybullet displacement test [default: they do]. The quick report never simulates, so --simulate without --metrics full or --top-k is refused.", show_default=False)] = None,
    refine: Annotated[bool, typer.Option("--refine", help="Refine each sampled hand with a short physics-aware optimisation: hands deeper inside the object than a tolerance are first moved out along its surface normal (translation only), then Adam steps on the synthesiser's energy (penetration out, finger pads and every hand segment within reach pulled onto the surface, thumb pulp held on its nearest region point, sampled pose as prior, joint limits). A hand keeps its sampled pose when no step lowers its energy. The report gives the metrics before and after. Settings: src/regiongrasp_cli/configs/refine.toml.")] = False,
    refine_steps: Annotated[Optional[int], typer.Option("--refine-steps", help="Adam steps of --refine (0: refine nothing, no push-out either) [default: steps in configs/refine.toml].", show_default=False)] = None,
    top_k: Annotated[Optional[int], typer.Option("--top-k", help="Sample -n grasps, keep the best K (1..N) by the quality score (its formula: src/regiongrasp_cli/metrics/README.md), numbered 0..K-1 in rank order, each with its score and sample_index. All N are measured with the full metrics whatever --metrics says (also with --no-metrics); with --no-simulate the score has no GD term.", show_default=False)] = None,
    oversample: Annotated[Optional[int], typer.Option("--oversample", metavar="M", help="Decode M x N latent samples and keep, in the order drawn, the first N that pass a quick check on the resampled cloud (the thumb pulp on the region and touching the surface, no hand point the model was trained on sunk deep, few cloud points inside the hand, contacts on opposite sides; limits in src/regiongrasp_cli/configs/screen.toml); short of N, the closest failures fill up and a warning says so. 1: the network's samples as they are. grasps.json's `screen` says how many passed. [default: oversample in configs/screen.toml]", show_default=False)] = None,
    preview: Annotated[bool, typer.Option("--preview", help="Also draw a PNG contact sheet of the grasps (sheet.png).")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print a summary of every run as JSON on stdout.")] = False,
) -> None:
    """Sample hand grasps whose thumb touches the region around each centre, and write them
    per mesh and region: grasps.json/.npz, one OBJ per hand, object.obj, region.ply, scene.glb,
    viewer.html (open it in any browser), and the metrics report (report.json/.md): by default
    the quick one, whose missing values (contact, IV, GD) `regiongrasp metrics OUTDIR` adds in place."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.mesh.load import UNIT_SCALE
    from regiongrasp_cli.rundir.write import check_output_dir

    if units not in UNIT_SCALE:
        raise InputError(f"--units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    if num_grasps <= 0:
        raise InputError(f"-n/--num-grasps must be positive, got {num_grasps}")
    if region_size <= 0:
        raise InputError(f"--region-size must be positive, got {region_size}")
    if oversample is not None and oversample < 1:
        raise InputError(f"--oversample must be at least 1, got {oversample}")
    if hand not in ("open", "mano"):
        raise InputError(f"--hand must be open or mano, got {hand!r}")
    if weights is not None and not weights.is_file():
        raise InputError(f"--weights file not found: {weights}")
    tier = _metrics_tier(metrics, no_metrics, simulate, top_k)
    simulate = simulate is not False
    set_torch_threads(threads)  # checks --threads before anything is read or written
    from regiongrasp_cli.grasps.rank import check_top_k
    from regiongrasp_cli.grasps.refine import RefineConfig

    check_top_k(top_k, num_grasps)
    # checks --refine-steps even without --refine
    refine_config = RefineConfig() if refine_steps is None else RefineConfig(steps=refine_steps)

    mesh_paths = list(meshes or [])
    if mesh_list is not None:
        mesh_paths += [(mesh_list.parent / line) for line in _read_lines(mesh_list, "--mesh-list")]
    if not mesh_paths:
        raise InputError("give at least one mesh (or --mesh-list)")

    from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest, generate as run_generate

    regions = [RegionRequest(center=parse_vector(c, "--center")) for c in (center or [])]
    regions += [RegionRequest(point_index=i) for i in (point_index or [])]
    if centers_csv is not None:
        regions += [RegionRequest(center=c) for c in _centres_from_csv(centers_csv)]
    if not regions:
        raise InputError("give a region: --center x,y,z, --point-index I or --centers-csv FILE")

    single = len(mesh_paths) == 1 and len(regions) == 1
    root = out if out is not None else Path(f"{mesh_paths[0].stem}-grasps" if single else "grasps-out")
    targets = {}
    for mesh in mesh_paths:
        for j, _ in enumerate(regions):
            targets[(str(mesh), j)] = root if single else root / (f"{mesh.stem}_r{j:02d}")
    if single:
        check_output_dir(root, overwrite)
    else:
        if root.exists() and not root.is_dir():
            raise InputError(f"--out {root} exists and is not a folder")
        if len({t.name for t in targets.values()}) != len(targets):
            raise InputError("two meshes share a file name; give them distinct names or separate calls")
        for target in targets.values():
            if target.exists():
                check_output_dir(target, overwrite)
        check_output_dir(root, overwrite=True)

    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.rundir.write import write_run

    sampler = GraspSampler.load(weights, hand=hand, mano_model=str(mano_model) if mano_model else None, device=device)
    from regiongrasp_cli.metrics.options import MetricsOptions

    options = GenerateOptions(
        num_grasps=num_grasps, seed=seed, region_size=region_size, units=units,
        command=shlex.join(["regiongrasp", *sys.argv[1:]]),
        refine=refine_config if refine else None,
        top_k=top_k, rank_metrics=MetricsOptions(simulate=simulate, seed=seed),
        **({} if oversample is None else {"oversample": oversample}),
    )
    if not single:
        root.mkdir(parents=True, exist_ok=True)
    summary = []
    mesh_index = {str(m): m for m in mesh_paths}
    region_index = {id(r): j for j, r in enumerate(regions)}

    reports: dict[str, dict] = {}
    if tier != "none":
        from regiongrasp_cli.grasps.measure import measure_folder
        from regiongrasp_cli.metrics.options import tier_options

        metric_options = tier_options(tier, simulate=simulate, seed=seed)

    def write(mesh: Path, request, grasps) -> None:
        target = targets[(str(mesh), region_index[id(request)])]

        def finalize(folder: Path) -> None:
            # `folder` is temporary, renamed into place once complete: plain writes suffice.
            if tier != "none":  # viewer.html shows grasps.json's metrics, so it is written after them
                reports[str(target)] = measure_folder(folder, metric_options, name=target.name, viewer=True, atomic=False,
                                                      full_command=shlex.join(["regiongrasp", "metrics", str(target)]))
            else:
                from regiongrasp_cli.view import write_viewer

                write_viewer(folder, atomic=False)
            if preview:
                from regiongrasp_cli.view.render import render_sheet

                sheet = render_sheet(folder)
                report_md = folder / "report.md"
                if report_md.is_file():  # the sheet goes into the report a person reads
                    report_md.write_text(report_md.read_text() + f"\n## Grasps\n\n![contact sheet]({sheet.name})\n")

        write_run(grasps.run_content(), target, overwrite=overwrite, finalize=finalize)
        row = {"mesh": str(mesh), "region": request.label(), "out": str(target), "num_grasps": len(grasps)}
        if str(target) in reports:
            from regiongrasp_cli.metrics.report import headline

            row["metrics"] = headline(reports[str(target)]["summary"])
        summary.append(row)
        typer.echo(f"wrote {target} ({len(grasps)} grasps, {request.label()})", err=True)

    meshes = [mesh_index[str(m)] for m in mesh_paths]
    if len(targets) > 1 and top_k is None:  # a batch: each folder written while the next run samples
        from regiongrasp_cli.grasps.background import BackgroundWriter

        with BackgroundWriter(write) as writer:
            run_generate(meshes, regions, sampler, options, on_result=writer)
    else:
        run_generate(meshes, regions, sampler, options, on_result=write)
    if json_out:
        print_json({"runs": summary})
