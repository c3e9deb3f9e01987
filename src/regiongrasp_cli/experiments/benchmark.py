"""The benchmark: generate on a split of the object library and score it in the paper's Table 1 layout.

Protocol (`regiongrasp metrics --benchmark SPLIT`):

- Objects: the first K ids of the split in `synth.library.object_ids` order (families
  interleaved, so the first K span the families; the order `regiongrasp synth --split`
  uses, so a synth dataset of the same split covers the same objects). Each object is the
  library's cached repaired mesh, resampled to the weights' N points with seed 0
  (`experiments.dataset.library_object`), as in training and synthesis.
- Regions: R per object, centred on the first R farthest-point samples of the object's
  points (FPS from point 0: the synthesiser's thumb targets), R = 16 patches each. Regions
  do not depend on a ground truth, so rows stay comparable with and without `--gt`.
- Samples: S grasps per object and region with each set of weights (latent noise seeded with
  seed + 1000 x object index + region index), and the same again with the region mask
  removed (the `no-region` baseline: the same model and noise, an all-False region, as
  `GraspSampler.sample(mask_region=True)`).
- Screened (`--oversample M`, default generate's): each weights' grasps as `generate
  --oversample M` gives them (M x S decoded with the same seed, the first S that pass
  `grasps.screen` kept), a further row; the model row stays the network's own samples.
  `--oversample 1` leaves the row out.
- Refined (`--refine`): each weights' screened grasps (the model row's with
  `--oversample 1`: the very same hands) refined by `grasps.refine.refine_grasps` as
  `generate --refine` does (`grasps.generate.refiner`: one SDF scene per object), scored as a
  further row; the refined row is paired grasp for grasp with the row above it.
- Ground truth (`--gt DATASET`): the dataset's grasps on the same objects (every region the
  dataset has for them), scored the same way; GDR of a row = its mean GD / their mean GD.
- Rotated copies (`--rotations K`): each object also turned by K random rotations (uniform
  over SO(3), seeded per object; about its points' mean) and resampled as the upright one;
  the same regions turned with it, the same latent seeds; every row then has a twin "NAME,
  rotated xK" of the copies' grasps beside it, so a model's dependence on the pose of a mesh
  shows as the difference of the two rows. Gravity in the simulation stays -z.
- Every grasp is scored by `metrics.evaluate` (the definitions in metrics/README.md); one
  (object, region) folder is one DivDist group.

Modules: this one says what a benchmark is (options, rows, result); `benchmark_generate`
makes the rows' grasps, `benchmark_score` scores them, `benchmark_table` lays out the table,
`benchmark_run.run_benchmark` drives the whole.

Shape letters: K objects, R regions, S samples per region.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.screen import DEFAULT_OVERSAMPLE as OVERSAMPLE
from regiongrasp_cli.metrics.options import MetricsOptions

if TYPE_CHECKING:
    from regiongrasp_cli.grasps.refine import RefineConfig

BENCHMARK_SPLITS = ("test", "val", "ood")
BASELINES = ("no-region",)
DEFAULT_OBJECTS = 4
"""Default K: 4 objects x 5 regions x 20 samples x 2 rows = 800 grasps, a few minutes on 2 cores."""
DEFAULT_REGIONS = 5
DEFAULT_SAMPLES = 20
REGION_SIZE = 16
MAX_ROTATIONS = 64
SEED_STRIDE = 1000
"""Seed of object i, region j: seed + SEED_STRIDE * i + j (stable when K or R change)."""

COLUMNS = ("CR (%)", "CCA/IV (cm^-1)", "IV (cm^3)", "GD (cm)", "GDR", "DivDist (mm)", "region contact (%)",
           "CA (cm^2)", "force closure (%)", "grip success (%)")
"""Table columns after method, split and grasps. IV, GD and CA are means over the grasps
(the paper's CCA/IV and GDR are built from means); GDR only with a ground truth. Force
closure (epsilon > 0.001) and grip success (held in all six directions) are shares of the
row's grasps (`metrics.holding`); grip success is "-" with --no-grip."""


@dataclass(frozen=True)
class BenchmarkOptions:
    """What to run. weights: paths (None = the bundled weights), one model row each;
    baselines: names from BASELINES, one row per weights each; refine: a refinement config
    for a further "refined" row per weights (None: no such row); ground_truth: a grasp
    dataset folder or None; object_ids: explicit library ids instead of the split's first
    `num_objects` (Python use)."""

    split: str
    num_objects: int = DEFAULT_OBJECTS
    regions: int = DEFAULT_REGIONS
    samples: int = DEFAULT_SAMPLES
    weights: tuple[str | None, ...] = (None,)
    baselines: tuple[str, ...] = BASELINES
    ground_truth: Path | None = None
    seed: int = 0
    workers: int = 1
    region_size: int = REGION_SIZE
    metrics: MetricsOptions = field(default_factory=MetricsOptions)
    object_ids: tuple[str, ...] | None = None
    refine: "RefineConfig | None" = None
    oversample: int = OVERSAMPLE  # > 1: also a row "NAME, screened xM" per weights (`generate --oversample M`)
    rotations: int = 0  # K > 0: each row's twin on K rotated copies of each object

    def check(self) -> None:
        """Raise InputError (one line, naming the option) for anything unusable."""
        if self.split not in BENCHMARK_SPLITS:
            raise InputError(f"--benchmark must be one of {', '.join(BENCHMARK_SPLITS)}, got {self.split!r}")
        for name, value in (("--objects", self.num_objects), ("--regions", self.regions),
                            ("--samples", self.samples), ("--workers", self.workers),
                            ("--oversample", self.oversample)):
            if value < 1:
                raise InputError(f"{name} must be at least 1, got {value}")
        if not 0 <= self.rotations <= MAX_ROTATIONS:
            raise InputError(f"--rotations must be in 0..{MAX_ROTATIONS}, got {self.rotations}")
        if not 1 <= self.region_size <= 128:
            raise InputError(f"--region-size must be in 1..128, got {self.region_size}")
        for b in self.baselines:
            if b not in BASELINES:
                raise InputError(f"--baseline must be one of {', '.join(BASELINES)} or none, got {b!r}")
        if not self.weights:
            raise InputError("give at least one --weights")
        for w in self.weights:
            if w is not None and not Path(w).is_file():
                raise InputError(f"--weights {w} does not exist")
        if self.ground_truth is not None:
            from regiongrasp_cli.experiments.dataset import is_grasp_dataset

            gt = Path(self.ground_truth)
            if not gt.is_dir():
                raise InputError(f"--gt {gt} does not exist or is not a folder")
            if not is_grasp_dataset(gt):
                raise InputError(f"--gt {gt} is not a grasp dataset (manifest.json of format regiongrasp-grasps/1)")
            if not self.metrics.simulate:
                raise InputError("--gt needs the simulation (GDR compares displacements); drop --no-sim")


@dataclass(frozen=True)
class BenchmarkRow:
    """One table row: label, kind ("model", "screened", "refined", "baseline" or "ground truth"), the weights file
    (None for the ground truth), the grasps scored, the column values and the run summary."""

    label: str
    kind: str
    weights: str | None
    num_grasps: int
    values: dict
    summary: dict


@dataclass(frozen=True)
class BenchmarkResult:
    """The whole benchmark: settings, objects, regions (anchor point ids per object), rows,
    wall times (s) and notes."""

    split: str
    object_ids: tuple[str, ...]
    regions: dict
    rows: tuple[BenchmarkRow, ...]
    settings: dict
    seconds: dict
    notes: tuple[str, ...] = ()

    @property
    def columns(self) -> tuple[str, ...]:
        has_gt = any(r.kind == "ground truth" for r in self.rows)
        return tuple(c for c in COLUMNS if c != "GDR" or has_gt)


def benchmark_options(
    split: str,
    *,
    objects: int | None = None,
    regions: int | None = None,
    samples: int | None = None,
    weights: Sequence[str | Path] | None = None,
    baselines: Sequence[str] | None = None,
    refine: bool = False,
    refine_steps: int | None = None,
    ground_truth: Sequence[str | Path] | None = None,
    workers: int | None = None,
    seed: int = 0,
    oversample: int | None = None,
    rotations: int | None = None,
    simulate: bool = True,
    grip: bool = True,
    strict: bool = False,
    gravity_axis: str = "-z",
) -> BenchmarkOptions:
    """Checked options from the values of `regiongrasp metrics --benchmark` (None: the
    default; baselines ("none",): no baseline row; ground_truth: at most one folder;
    refine_steps only with refine; workers None: `metrics.options.default_workers()`)."""
    from regiongrasp_cli.metrics.options import default_workers
    from regiongrasp_cli.physics.simulate import SimSettings

    if refine_steps is not None and not refine:
        raise InputError("--refine-steps goes with --refine")
    if ground_truth is not None and len(ground_truth) != 1:
        raise InputError("--benchmark takes one --gt dataset folder")
    baselines = tuple(baselines) if baselines is not None else BASELINES
    if "none" in baselines:
        if len(baselines) > 1:
            raise InputError("--baseline none cannot be combined with other baselines")
        baselines = ()
    refine_config = None
    if refine:
        from regiongrasp_cli.grasps.refine import RefineConfig

        refine_config = RefineConfig() if refine_steps is None else RefineConfig(steps=refine_steps)
    options = BenchmarkOptions(
        split=split,
        num_objects=DEFAULT_OBJECTS if objects is None else objects,
        regions=DEFAULT_REGIONS if regions is None else regions,
        samples=DEFAULT_SAMPLES if samples is None else samples,
        weights=tuple(str(w) for w in weights) if weights else (None,),
        baselines=baselines,
        ground_truth=ground_truth[0] if ground_truth else None,
        seed=seed,
        workers=default_workers() if workers is None else workers,
        metrics=MetricsOptions(simulate=simulate, grip=grip, strict=strict, sim=SimSettings(gravity_axis=gravity_axis),
                               seed=seed),
        refine=refine_config,
        oversample=OVERSAMPLE if oversample is None else oversample,
        rotations=0 if rotations is None else rotations,
    )
    options.check()
    return options
