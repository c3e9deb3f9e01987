"""Scoring folders into one report: what `regiongrasp metrics OUTDIR...` does, as one call.

Inputs are generate folders, folders holding such folders, or grasp datasets (written as
run folders first, `experiments.dataset.run_folders`); a ground truth gives GDR. A single
generate folder scored into itself gets what `generate` writes (`grasps.measure.measure_folder`):
the report, each grasp's metrics in grasps.json and viewer.html, every file replaced
atomically, report.json last. That is how the full report replaces generate's quick one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from regiongrasp_cli.errors import InputError


@dataclass(frozen=True)
class ScoreResult:
    """The report (`metrics.build.build_report`'s dict) and the files written."""

    report: dict
    written: list[Path]

    @property
    def headline(self) -> dict:
        """The headline values (`metrics.report.headline`) of the summary."""
        from regiongrasp_cli.metrics.report import headline

        return headline(self.report["summary"])


def check_scoring_options(workers: int | None, gravity_axis: str, seed: int | None = None) -> None:
    """InputError for --workers below 1, an unknown --gravity-axis or a --seed out of range."""
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if seed is not None:
        from regiongrasp_cli.limits import check_seed

        check_seed(seed)
    from regiongrasp_cli.physics.simulate import GRAVITY_DIRECTIONS

    if gravity_axis not in GRAVITY_DIRECTIONS:
        raise InputError(f"--gravity-axis must be one of {', '.join(GRAVITY_DIRECTIONS)}, got {gravity_axis!r}")


def report_seed(folder: Path) -> int:
    """The seed of FOLDER/report.json (generate's: its --seed), or 0 without one; a report.json
    that is not JSON (or nested too deeply) is an InputError naming it (`rundir.read.read_report`)."""
    from regiongrasp_cli.rundir.read import read_report

    settings = read_report(folder).get("settings")
    seed = settings.get("seed") if isinstance(settings, dict) else None
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else 0


def score_folders(
    outdirs: Sequence[Path],
    out: Path | None = None,
    *,
    workers: int = 1,
    simulate: bool = True,
    grip: bool = True,
    strict: bool = False,
    gravity_axis: str = "-z",
    ground_truth: Sequence[Path] | None = None,
    cloud_only: bool = False,
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ScoreResult:
    """Score `outdirs` into one report written to `out` (default: the one folder given).

    seed None: 0, or for one generate folder scored in place the seed of the report it
    replaces. progress(grasps done, grasps in all), first with 0 done."""
    import tempfile

    check_scoring_options(workers, gravity_axis, seed)
    outdirs = [Path(p) for p in outdirs]
    if out is None:
        if len(outdirs) != 1:
            raise InputError("give --out for the report when scoring several folders")
        out = outdirs[0]
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    import os

    made = not out.exists()  # as generate --out does, a new report folder is made (and removed on failure)
    if made and not out.resolve().parent.is_dir():
        raise InputError(f"--out parent folder {out.resolve().parent} does not exist")
    if not os.access(out if not made else out.resolve().parent, os.W_OK):
        raise InputError(f"--out {out} is not writable")
    if ground_truth and not simulate:
        raise InputError("--ground-truth needs the simulation (GDR compares displacements); drop --no-sim")
    if made:
        out.mkdir()
    try:
        with tempfile.TemporaryDirectory(prefix="regiongrasp-metrics-") as tmp:
            (Path(tmp) / "runs").mkdir()
            (Path(tmp) / "gt").mkdir()
            return _score(outdirs, Path(tmp), out, workers=workers, simulate=simulate, grip=grip, strict=strict,
                          gravity_axis=gravity_axis, ground_truth=ground_truth, cloud_only=cloud_only, seed=seed,
                          progress=progress)
    except BaseException:
        if made and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise


def _score(outdirs, tmp, out, *, workers, simulate, grip, strict, gravity_axis, ground_truth, cloud_only, seed,
           progress) -> ScoreResult:
    import json
    import shlex

    from regiongrasp_cli.experiments.dataset import run_folders
    from regiongrasp_cli.metrics.report import HISTOGRAMS, write_report
    from regiongrasp_cli.metrics.build import build_report
    from regiongrasp_cli.metrics.evaluate import evaluate_runs
    from regiongrasp_cli.metrics.options import MetricsOptions
    from regiongrasp_cli.metrics.shapes import warn_once_about_parts
    from regiongrasp_cli.rundir.read import load_run
    from regiongrasp_cli.physics.simulate import SimSettings

    folders, shown = run_folders(outdirs, tmp / "runs")
    gt_folders = run_folders(ground_truth, tmp / "gt")[0] if ground_truth else []
    runs = [load_run(f, cloud_only=cloud_only) for f in folders]
    gt_runs = [load_run(f) for f in gt_folders]
    # One generate folder scored into itself: the report of `generate` again (its before/after
    # blocks of a --refine run, each grasp's metrics in grasps.json, viewer.html), with the seed
    # of the report it replaces unless --seed says otherwise, so a quick report becomes the
    # full one in place.
    in_place = (len(folders) == 1 and not gt_runs and folders[0] == outdirs[0] and folders[0].resolve() == out.resolve()
                and (out / "grasps.json").is_file())
    doc = json.loads((out / "grasps.json").read_text()) if in_place else {}
    in_place = isinstance(doc.get("grasps"), list) and len(doc["grasps"]) == runs[0].num_grasps
    refined = in_place and "refine" in doc
    if seed is None:
        seed = report_seed(out) if in_place else 0
    options = MetricsOptions(simulate=simulate, grip=grip, strict=strict, sim=SimSettings(gravity_axis=gravity_axis),
                             seed=seed, cloud_only=cloud_only)
    notes = [n for n in [warn_once_about_parts(options)] if n]
    total = sum(r.num_grasps for r in runs) * (2 if refined else 1) + sum(r.num_grasps for r in gt_runs)
    full_command = shlex.join(["regiongrasp", "metrics", *map(str, outdirs)] + ([] if out == outdirs[0] else ["--out", str(out)]))
    done = 0

    def advance(n: int) -> None:
        nonlocal done
        done += n
        if progress is not None:
            progress(done, total)

    advance(0)
    if in_place:
        from regiongrasp_cli.grasps.measure import measure_folder

        report = measure_folder(out, options, notes=notes, workers=workers, viewer=True, full_command=full_command,
                                progress=advance)
        written = [out / n for n in ("report.json", "report.md", HISTOGRAMS, "grasps.json", "viewer.html") if (out / n).is_file()]
        return ScoreResult(report, written)
    rows = evaluate_runs(runs, options, workers=workers, progress=advance)
    gd_gt = None
    if gt_runs:
        gt_options = MetricsOptions(simulate=True, sim=options.sim, seed=seed, closure=False, grip=False)  # GD only
        gt_rows = evaluate_runs(gt_runs, gt_options, workers=workers, progress=advance)
        gd_gt = [r["gd_cm"] for r in gt_rows if r.get("gd_cm") is not None]
    report = build_report(runs, rows, options, gd_ground_truth=gd_gt, notes=notes, full_command=full_command)
    for entry in report["inputs"]:  # grasp-dataset groups were written to a temporary folder
        entry["folder"] = shown.get(entry["folder"], entry["folder"])
    return ScoreResult(report, write_report(report, out))
