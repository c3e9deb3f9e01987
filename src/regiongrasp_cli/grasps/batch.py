"""`regiongrasp generate` as one library call: checked options, output folders, files, reports.

    from regiongrasp_cli.grasps.batch import BatchOptions, run_batch
    from regiongrasp_cli.grasps.generate import RegionRequest

    rows = run_batch(BatchOptions(out=Path("mug-grasps")), [Path("mug.obj")], [RegionRequest(center=(0, 0, 0.05))])

One mesh and one region write one folder (`out`, default MESH_STEM-grasps); more write one
folder per run under `out` (default grasps-out), named <mesh stem>_rNN. Each folder gets
the metrics report of its tier (`grasps.measure.measure_folder`; quick by default) and
viewer.html, and with `preview` a contact sheet. A batch without --top-k writes each folder
while the next run samples (`grasps.background`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from regiongrasp_cli.errors import InputError

if TYPE_CHECKING:
    from regiongrasp_cli.grasps.generate import GenerateOptions, RegionRequest
    from regiongrasp_cli.metrics.options import MetricsOptions

HANDS = ("open", "mano")
TIERS = ("quick", "full", "none")
NO_MESH = "give at least one mesh (or --mesh-list)"
NO_REGION = "give a region: --center x,y,z, --point-index I or --centers-csv FILE"


def read_lines(path: Path, what: str) -> list[str]:
    """The lines of a list file (`what` names it in errors), blank and '#' lines left out."""
    from regiongrasp_cli.inputs import regular_file_size

    regular_file_size(path, what)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {what} file {path}: {exc}") from None
    return [line.strip() for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def mesh_paths(meshes: Sequence[Path], mesh_list: Path | None = None) -> list[Path]:
    """`meshes`, then the paths of the --mesh-list file (relative to it); InputError for none."""
    paths = list(meshes)
    if mesh_list is not None:
        paths += [(mesh_list.parent / line) for line in read_lines(mesh_list, "--mesh-list")]
    if not paths:
        raise InputError(NO_MESH)
    return paths


@dataclass(frozen=True)
class BatchOptions:
    """What `run_batch` does: generate's options. metrics: the report's tier (quick, full or
    none; None: full with top_k, else quick); simulate: whether the full metrics simulate
    (None: they do; True needs the full tier or top_k); grip: the same for the grip test; refine_steps: None, the refinement's
    default; threads: torch's intra-op threads for the run (None leaves torch's setting);
    command: the command line recorded in grasps.json."""

    num_grasps: int = 20
    region_size: int = 16
    seed: int = 0
    units: str = "m"
    out: Path | None = None
    overwrite: bool = False
    weights: Path | None = None
    hand: str = "open"
    mano_model: Path | None = None
    device: str = "auto"
    threads: int | None = None
    metrics: str | None = None
    simulate: bool | None = None
    grip: bool | None = None
    refine: bool = False
    hold: bool = False  # keep grasps that pass the grip test first (`grasps.hold`)
    refine_steps: int | None = None
    top_k: int | None = None
    oversample: int | None = None  # None: oversample of configs/screen.toml
    reach_cm: float | None = None  # None: points.crop.HAND_REACH_M; 0: the whole object
    preview: bool = False
    command: str = ""

    @property
    def oversample_used(self) -> int:
        """--oversample as given, else screen.toml's: hold_oversample with --hold, oversample without."""
        from regiongrasp_cli.grasps.screen import DEFAULT_OVERSAMPLE, HOLD_OVERSAMPLE

        return self.oversample or (HOLD_OVERSAMPLE if self.hold else DEFAULT_OVERSAMPLE)

    @property
    def tier(self) -> str:
        return self.metrics if self.metrics is not None else ("full" if self.top_k is not None else "quick")

    def check(self) -> None:
        """InputError (one line, naming the option) for anything unusable; reads no mesh."""
        from regiongrasp_cli.grasps.rank import check_top_k
        from regiongrasp_cli.mesh.load import UNIT_SCALE

        if self.units not in UNIT_SCALE:
            raise InputError(f"--units must be one of {', '.join(UNIT_SCALE)}, got {self.units!r}")
        from regiongrasp_cli.limits import check_decoded, check_seed, check_threads

        check_decoded(self.num_grasps, self.oversample_used)
        check_seed(self.seed)
        check_threads(self.threads)
        if self.region_size <= 0:
            raise InputError(f"--region-size must be positive, got {self.region_size}")
        if self.oversample is not None and self.oversample < 1:
            raise InputError(f"--oversample must be at least 1, got {self.oversample}")
        if self.reach_cm is not None:
            from regiongrasp_cli.points.crop import check_reach

            check_reach(self.reach_cm / 100.0)
        if self.hand not in HANDS:
            raise InputError(f"--hand must be open or mano, got {self.hand!r}")
        if self.weights is not None:
            from regiongrasp_cli.inputs import regular_file_size

            regular_file_size(self.weights, "--weights")
        tier = self.tier
        if tier not in TIERS:
            raise InputError(f"--metrics must be quick, full or none, got {tier!r}")
        if self.simulate and tier != "full" and self.top_k is None:
            raise InputError(f"--simulate goes with --metrics full or --top-k: the {tier} report has no simulation")
        if self.grip and tier != "full" and self.top_k is None:
            raise InputError(f"--grip goes with --metrics full or --top-k: the {tier} report has no grip test")
        check_top_k(self.top_k, self.num_grasps)
        self.refine_config()  # checks refine_steps even without refine

    def generate_options(self) -> "GenerateOptions":
        """The `grasps.generate.GenerateOptions` of these options (check() them first)."""
        from regiongrasp_cli.grasps.generate import GenerateOptions
        from regiongrasp_cli.metrics.options import MetricsOptions

        simulate, grip = self.simulate is not False, self.grip is not False
        return GenerateOptions(
            num_grasps=self.num_grasps, seed=self.seed, region_size=self.region_size, units=self.units,
            command=self.command, refine=self.refine_config() if self.refine else None,
            top_k=self.top_k, rank_metrics=MetricsOptions(simulate=simulate, grip=grip, seed=self.seed),
            hold=self.hold, oversample=self.oversample_used,
            **({} if self.reach_cm is None else {"reach_m": float(self.reach_cm) / 100.0 or None}),
        )

    def metric_options(self) -> "MetricsOptions | None":
        """What each folder's report measures (`metrics.options.tier_options`); None for no report."""
        if self.tier == "none":
            return None
        from regiongrasp_cli.metrics.options import tier_options

        return tier_options(self.tier, simulate=self.simulate is not False, grip=self.grip is not False, seed=self.seed)

    def refine_config(self):
        """The refinement's `grasps.refine.RefineConfig` (of refine_steps)."""
        from regiongrasp_cli.grasps.refine import RefineConfig

        return RefineConfig() if self.refine_steps is None else RefineConfig(steps=self.refine_steps)


def output_targets(meshes: Sequence[Path], regions: Sequence, out: Path | None, overwrite: bool) -> tuple[Path, dict]:
    """The output root and each run's folder, keyed (str(mesh), region index), checked: a
    single run's folder (one mesh, one region: the root itself) new or empty (or overwrite),
    a batch's root a folder and its run folders distinct and new (or overwrite)."""
    from regiongrasp_cli.rundir.write import check_output_dir

    seen = set()
    for mesh in meshes:
        key = str(Path(mesh).resolve())
        if key in seen:
            raise InputError(f"mesh {mesh} is given twice; give each mesh once (several regions: repeat --center)")
        seen.add(key)
    single = len(meshes) == 1 and len(regions) == 1
    root = out if out is not None else Path(f"{meshes[0].stem}-grasps" if single else "grasps-out")
    targets = {}
    for mesh in meshes:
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
        check_output_dir(root, overwrite=True, holds_runs=True)
    return root, targets


def run_batch(
    options: BatchOptions,
    meshes: Sequence[Path],
    regions: Sequence[RegionRequest],
    on_written: Callable[[dict], None] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[dict]:
    """Generate every (mesh, region) run and write its folder; returns one row per run (mesh,
    region label, out folder, num_grasps, the report's headline as `metrics`), in run order,
    also given to on_written as each folder is complete. progress(stage, done, total): "runs",
    the folders written of all (a batch of several runs), and the "refining" steps of
    `grasps.generate.generate`. InputError for bad options or input, before anything is written."""
    options.check()
    if not meshes:
        raise InputError(NO_MESH)
    if not regions:
        raise InputError(NO_REGION)
    if options.threads is not None:
        import torch

        torch.set_num_threads(options.threads)  # bounded by options.check()
    meshes = [Path(m) for m in meshes]
    root, targets = output_targets(meshes, regions, options.out, options.overwrite)

    from regiongrasp_cli.grasps.sampler import GraspSampler

    mano = str(options.mano_model) if options.mano_model else None
    sampler = GraspSampler.load(options.weights, hand=options.hand, mano_model=mano, device=options.device)
    generate_options = options.generate_options()
    made_root = not (len(meshes) == 1 and len(regions) == 1) and not root.exists()
    if not (len(meshes) == 1 and len(regions) == 1):  # a batch: the root holds the run folders
        root.mkdir(parents=True, exist_ok=True)
    try:
        return _run_all(options, meshes, regions, sampler, generate_options, root, targets, on_written, progress)
    except BaseException:
        if made_root and root.is_dir() and not any(root.iterdir()):
            root.rmdir()  # a batch that failed before its first folder leaves nothing behind
        raise


def _run_all(options, meshes, regions, sampler, generate_options, root, targets, on_written, progress) -> list[dict]:
    """The runs of `run_batch`, written into their target folders (see there)."""
    from regiongrasp_cli.grasps.folder import write_run_folder
    from regiongrasp_cli.grasps.generate import generate as run_generate

    rows = []
    region_index = {id(r): j for j, r in enumerate(regions)}
    metric_options = options.metric_options()

    def write(mesh: Path, request, grasps) -> None:
        target = targets[(str(mesh), region_index[id(request)])]
        report = write_run_folder(grasps, target, metric_options, overwrite=options.overwrite, preview=options.preview)
        row = {"mesh": str(mesh), "region": request.label(), "out": str(target), "num_grasps": len(grasps)}
        if report is not None:
            from regiongrasp_cli.metrics.report import headline

            row["metrics"] = headline(report["summary"])
        rows.append(row)
        if on_written is not None:
            on_written(row)
        if progress is not None and len(targets) > 1:
            progress("runs", len(rows), len(targets))

    if progress is not None and len(targets) > 1:
        progress("runs", 0, len(targets))
    if len(targets) > 1 and options.top_k is None:  # a batch: each folder written while the next run samples
        from regiongrasp_cli.grasps.background import BackgroundWriter

        with BackgroundWriter(write) as writer:
            run_generate(meshes, regions, sampler, generate_options, on_result=writer, progress=progress)
    else:
        run_generate(meshes, regions, sampler, generate_options, on_result=write, progress=progress)
    return rows
