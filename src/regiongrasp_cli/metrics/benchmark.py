"""The benchmark: generate on a split of the object library and score it in the paper's Table 1 layout.

Protocol (`regiongrasp metrics --benchmark SPLIT`):

- Objects: the first K ids of the split in `synth.library.object_ids` order (families
  interleaved, so the first K span the families; the order `regiongrasp synth --split`
  uses, so a synth dataset of the same split covers the same objects). Each object is the
  library's cached repaired mesh, resampled to the weights' N points with seed 0
  (`metrics.dataset.library_object`), as in training and synthesis.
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
- Every grasp is scored by `metrics.evaluate` (the definitions in metrics/README.md); one
  (object, region) folder is one DivDist group.

Shape letters: K objects, R regions, S samples per region.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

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
SEED_STRIDE = 1000
"""Seed of object i, region j: seed + SEED_STRIDE * i + j (stable when K or R change)."""

COLUMNS = ("CR (%)", "CCA/IV (cm^-1)", "IV (cm^3)", "GD (cm)", "GDR", "DivDist (mm)", "region contact (%)",
           "CA (cm^2)")
"""Table columns after method, split and grasps. IV, GD and CA are means over the grasps
(the paper's CCA/IV and GDR are built from means); GDR only with a ground truth."""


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

    def check(self) -> None:
        """Raise InputError (one line, naming the option) for anything unusable."""
        if self.split not in BENCHMARK_SPLITS:
            raise InputError(f"--benchmark must be one of {', '.join(BENCHMARK_SPLITS)}, got {self.split!r}")
        for name, value in (("--objects", self.num_objects), ("--regions", self.regions),
                            ("--samples", self.samples), ("--workers", self.workers),
                            ("--oversample", self.oversample)):
            if value < 1:
                raise InputError(f"{name} must be at least 1, got {value}")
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
            from regiongrasp_cli.metrics.dataset import is_grasp_dataset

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


def split_objects(split: str, count: int) -> list[str]:
    """The first `count` ids of `split` in the synthesiser's order (families interleaved)."""
    from regiongrasp_cli.synth.library import object_ids

    ids = object_ids(split)
    if count > len(ids):
        raise InputError(f"--objects {count}: the {split} split has {len(ids)} objects")
    return ids[:count]


def region_anchors(points: np.ndarray, count: int) -> np.ndarray:
    """(R,) region centres: farthest-point samples of the (N, 3) points, starting at point 0."""
    import torch

    from regiongrasp_cli.ops.fps import farthest_point_sample

    if count > len(points):
        raise InputError(f"--regions {count}: the object has only {len(points)} points")
    pts = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float64))[None]
    return farthest_point_sample(pts, count)[0].numpy().astype(np.int64)


def row_values(summary: dict, ground_truth: bool) -> dict:
    """The table's values from a run summary (`metrics.build.build_report(...)["summary"]`)."""
    n, r = summary["numbers"], summary["rates"]
    rc = r["region_contact"]["rate"]
    return {
        "CR (%)": summary["cr_percent"],
        "CCA/IV (cm^-1)": summary["cca_iv"],
        "IV (cm^3)": n["iv_cm3"]["mean"],
        "GD (cm)": n["gd_cm"]["mean"],
        "GDR": None if ground_truth else summary["gdr"],
        # The ground truth has a few grasps per region, not S samples: no diversity to measure.
        "DivDist (mm)": None if ground_truth else summary["divdist"]["rms_mm"],
        "region contact (%)": None if rc is None else 100.0 * rc,
        "CA (cm^2)": n["contact_area_cm2"]["mean"],
    }


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in text)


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
    """Generate, score and tabulate (see the module docstring).

    out: a new folder for the per-run outputs (generate folders per row, each row's
    report.json / report.md, table.md and benchmark.json), published all at once at the end;
    None keeps them in a temporary folder that is removed. progress(stage, done, total) with
    stage "generating" (runs) or "scoring" (grasps).
    """
    from regiongrasp_cli.grasps.generate import GenerateOptions, grasp_set_for, refiner
    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.resources import default_weights_path
    from regiongrasp_cli.metrics.build import build_report
    from regiongrasp_cli.metrics.dataset import library_object, write_dataset_runs
    from regiongrasp_cli.metrics.evaluate import evaluate_runs
    from regiongrasp_cli.metrics.report import write_report
    from regiongrasp_cli.metrics.shapes import warn_once_about_parts
    from regiongrasp_cli.outputs import default_mode
    from regiongrasp_cli.points.region import select_region
    from regiongrasp_cli.rundir.read import load_run
    from regiongrasp_cli.rundir.write import check_output_dir, write_run

    options.check()
    start, cpu_start = time.perf_counter(), _cpu_seconds()
    if out is not None:
        out = check_output_dir(out, overwrite=False)
    object_ids = list(options.object_ids) if options.object_ids else split_objects(options.split, options.num_objects)
    metrics = replace(options.metrics, seed=options.seed)
    weights = [Path(w) if w is not None else default_weights_path() for w in options.weights]
    samplers = [GraspSampler.load(w, device="cpu") for w in weights]
    m = samplers[0].config
    for w, s in zip(weights, samplers):
        c = s.config
        if (c.num_points, c.o_enc.num_patches, c.o_enc.patch_size) != (m.num_points, m.o_enc.num_patches, m.o_enc.patch_size):
            raise InputError(f"--weights {w.name} uses another object sampling than {weights[0].name}; benchmark them apart")

    refiners = [refiner(s, options.refine) for s in samplers] if options.refine is not None else []

    # Rows: each weights file, its refined grasps, then its baselines. Labels and folder names stay unique.
    rows_spec = []  # (label, kind, weights index, mask_region, folder name)
    for i, w in enumerate(weights):
        stem = w.stem + (" (bundled)" if options.weights[i] is None else "")
        if len(weights) > 1:
            stem = f"{i + 1}: {stem}"
        rows_spec.append((stem, "model", i, False, _slug(f"{i + 1}-{w.stem}")))
        if options.oversample > 1:
            rows_spec.append((f"{stem}, screened x{options.oversample}", "screened", i, False,
                              _slug(f"{i + 1}-{w.stem}-screened")))
        if refiners:  # refines the grasps of the row above it (screened when there is that row)
            screened = f", screened x{options.oversample}" if options.oversample > 1 else ""
            rows_spec.append((f"{stem}{screened}, refined", "refined", i, False, _slug(f"{i + 1}-{w.stem}-refined")))
        for b in options.baselines:
            rows_spec.append((f"{stem}, region mask removed", "baseline", i, True, _slug(f"{i + 1}-{w.stem}-{b}")))

    parent = (out.resolve().parent if out is not None else None)
    work = Path(tempfile.mkdtemp(prefix=".benchmark.", suffix=".partial", dir=parent))
    try:
        os.chmod(work, default_mode(directory=True))
        for spec in rows_spec:
            (work / spec[4]).mkdir()
        # 1. Generate.
        total_runs = len(object_ids) * options.regions * len(rows_spec)
        done = 0
        folders: dict[str, list[Path]] = {spec[4]: [] for spec in rows_spec}
        regions: dict[str, list[int]] = {}
        network_s, refine_s = [], 0.0
        sampled = {}  # weights index -> the model row's grasps of this object and region
        t_gen = time.perf_counter()
        for i, oid in enumerate(object_ids):
            obj = library_object(oid, num_points=m.num_points, num_patches=m.o_enc.num_patches,
                                 patch_size=m.o_enc.patch_size)
            anchors = region_anchors(obj.sample.points, options.regions)
            regions[oid] = anchors.tolist()
            for j, anchor in enumerate(anchors):
                region = select_region(obj, center=tuple(float(x) for x in obj.sample.points[anchor]),
                                       region_size=options.region_size)
                seed = options.seed + SEED_STRIDE * i + j
                for label, kind, wi, mask, name in rows_spec:
                    tag = {"benchmark": {"object_id": oid, "region": j, "row": label}}
                    if kind == "refined":  # the model row's hands (listed just before): paired rows
                        grasps = refiners[wi](sampled[wi])
                        grasps = replace(grasps, meta={**grasps.meta, **tag})
                        refine_s += grasps.meta["timing_s"]["refine"]
                    else:
                        gen = GenerateOptions(num_grasps=options.samples, seed=seed, region_size=options.region_size,
                                              mask_region=mask, extra_meta=tag,
                                              oversample=options.oversample if kind == "screened" else 1,
                                              command=f"regiongrasp metrics --benchmark {options.split}")
                        grasps = grasp_set_for(samplers[wi], obj, region, gen, seed)
                    if kind == "model":
                        network_s.append(grasps.meta["timing_s"]["network"])
                    if kind in ("model", "screened"):  # the refined row refines the last of these
                        sampled[wi] = grasps
                    folders[name].append(write_run(grasps.run_content(), work / name / f"{oid}_r{j}"))
                    done += 1
                    if progress:
                        progress("generating", done, total_runs)
        seconds = {"generate": time.perf_counter() - t_gen}
        if refiners:
            seconds["refine"] = refine_s  # of "generate"

        # 2. The ground truth of the same objects.
        notes = [n for n in [warn_once_about_parts(metrics)] if n]
        gt_folders: list[Path] = []
        if options.ground_truth is not None:
            from regiongrasp_cli.dataset.format import read_grasp_dataset

            have = set(np.asarray(read_grasp_dataset(options.ground_truth).arrays["object_id"]).astype(str))
            covered = [o for o in object_ids if o in have]
            if not covered:
                raise InputError(f"--gt {options.ground_truth} has no grasps of the benchmark's objects "
                                 f"({', '.join(object_ids[:4])}{', ...' if len(object_ids) > 4 else ''})")
            missing = [o for o in object_ids if o not in have]
            if missing:
                notes.append(f"no ground truth for {len(missing)} of {len(object_ids)} objects "
                             f"({', '.join(missing)}): GDR uses the ground truth of the other objects")
            (work / "ground-truth").mkdir()
            gt_folders = write_dataset_runs(options.ground_truth, work / "ground-truth", covered)

        # 3. Score everything in one pass (one pool of workers).
        all_runs = [(name, load_run(f)) for name, fs in folders.items() for f in fs]
        all_runs += [("ground-truth", load_run(f)) for f in gt_folders]
        total = sum(r.num_grasps for _, r in all_runs)
        scored = 0

        def advance(n: int) -> None:
            nonlocal scored
            scored += n
            if progress:
                progress("scoring", scored, total)

        t_score = time.perf_counter()
        per_grasp = evaluate_runs([r for _, r in all_runs], metrics, workers=options.workers, progress=advance)
        seconds["score"] = time.perf_counter() - t_score
        by_row: dict[str, tuple[list, list]] = {}
        at = 0
        for name, run in all_runs:
            runs, rows = by_row.setdefault(name, ([], []))
            runs.append(run)
            rows.extend(per_grasp[at: at + run.num_grasps])
            at += run.num_grasps

        # 4. Reports and the table.
        gd_gt = None
        specs = [(label, kind, wi, name) for label, kind, wi, _, name in rows_spec]
        if gt_folders:
            gd_gt = [r["gd_cm"] for r in by_row["ground-truth"][1] if r.get("gd_cm") is not None]
            specs.append((f"ground truth ({Path(options.ground_truth).name})", "ground truth", None, "ground-truth"))
        table_rows = []
        for label, kind, wi, name in specs:
            runs, rows = by_row[name]
            report = build_report(runs, rows, metrics, gd_ground_truth=None if kind == "ground truth" else gd_gt,
                                  notes=notes)
            if out is not None:  # reports kept only with the per-run outputs (histograms cost a second each)
                write_report(report, work / name)
            table_rows.append(BenchmarkRow(label, kind, None if wi is None else str(weights[wi]), len(rows),
                                           row_values(report["summary"], kind == "ground truth"), report["summary"]))
        seconds["total"] = time.perf_counter() - start
        seconds["cpu"] = _cpu_seconds() - cpu_start
        if network_s:
            seconds["network_per_region_median"] = float(np.median(network_s))
        settings = {"objects": len(object_ids), "regions": options.regions, "samples": options.samples,
                    "region_size": options.region_size, "seed": options.seed, "workers": options.workers,
                    "baselines": list(options.baselines), "weights": [str(w) for w in weights],
                    "refine_steps": None if options.refine is None else options.refine.steps,
                    "oversample": options.oversample,
                    "ground_truth": None if options.ground_truth is None else str(options.ground_truth),
                    "simulate": metrics.simulate, "strict": metrics.strict, "gravity_axis": metrics.sim.gravity_axis}
        result = BenchmarkResult(options.split, tuple(object_ids), regions, tuple(table_rows), settings, seconds,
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


def _cell(value) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.2f}"


def table_markdown(result: BenchmarkResult) -> str:
    """The table in the layout of the paper's Table 1 (method, split, then the metrics)."""
    cols = result.columns
    lines = ["| method | split | grasps | " + " | ".join(cols) + " |", "|---|---|---|" + "---|" * len(cols)]
    for row in result.rows:
        lines.append(f"| {row.label} | {result.split} | {row.num_grasps} | "
                     + " | ".join(_cell(row.values[c]) for c in cols) + " |")
    return "\n".join(lines)


def result_json(result: BenchmarkResult) -> dict:
    """The result for --json and benchmark.json: settings, objects, regions, rows, times."""

    def clean(v):
        return None if v is None or not np.isfinite(v) else float(v)

    return {
        "split": result.split,
        "settings": result.settings,
        "objects": list(result.object_ids),
        "region_anchors": result.regions,
        "columns": list(result.columns),
        "rows": [{"method": r.label, "kind": r.kind, "weights": r.weights, "grasps": r.num_grasps,
                  **{c: clean(r.values[c]) for c in result.columns},
                  "GD median (cm)": clean(r.summary["numbers"]["gd_cm"]["median"]),
                  "IV median (cm^3)": clean(r.summary["numbers"]["iv_cm3"]["median"])}
                 for r in result.rows],
        "seconds": {k: round(v, 3) for k, v in result.seconds.items()},
        "notes": list(result.notes),
    }
