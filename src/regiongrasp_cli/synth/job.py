"""One `regiongrasp synth` run as library calls: checked options (`SynthJob`), what the run
will do (`plan_job`: the split's objects or a mesh folder's, this shard, the config, the
manifest's `made`) and the run itself (`run_job`, `synth.run.run_synth` on the library's
objects or on `synth.meshdir`'s)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from regiongrasp_cli.errors import InputError


@dataclass(frozen=True)
class SynthJob:
    """synth's options: out, the dataset folder; objects: the split's first K (0: all);
    shard: 'i/n'; poses: P > 0 replaces each of the objects by its P seeded resting poses
    (`<id>@p0` .. `<id>@p<P-1>`, `objects.poses`: the object set down on a table, rotated
    about z), so the data covers lying objects; 0 keeps the objects as modelled; threads: torch's threads (None leaves torch's setting); command: recorded in
    the manifest. families: only the objects of these library families (of the first K).
    mesh_dir: a folder of the user's meshes to synthesise on instead of the
    library's split (`synth.meshdir`; objects then counts its meshes in file-name order),
    their coordinates in `units` (m, cm or mm; None: m)."""

    out: Path
    split: str | None = None  # None: train (the library's objects), or none with mesh_dir
    objects: int = 0
    grasps_per_object: int = 40
    shard: str = "0/1"
    seed: int = 0
    batch_size: int = 32
    steps: int | None = None  # None: optim.steps of configs/fitting.toml
    targets_per_object: int = 32
    max_candidates_factor: int = 4
    give_up_after: int = 0
    betas_std: float = 0.0
    poses: int = 0
    threads: int | None = 1
    command: str = "regiongrasp synth"
    families: tuple[str, ...] = ()  # library families to keep (of the first K objects); () keeps all
    mesh_dir: Path | None = None
    units: str | None = None

    def check(self) -> tuple[int, int]:
        """InputError (one line, naming the option) for anything unusable; the shard (i, n)."""
        from regiongrasp_cli.synth.run import parse_shard

        for name, value in (("--grasps-per-object", self.grasps_per_object), ("--batch-size", self.batch_size),
                            ("--steps", self.steps), ("--targets", self.targets_per_object),
                            ("--max-candidates-factor", self.max_candidates_factor), ("--threads", self.threads)):
            if value is not None and value <= 0:
                raise InputError(f"{name} must be positive, got {value}")
        if self.give_up_after < 0:
            raise InputError(f"--give-up-after must be 0 (never) or positive, got {self.give_up_after}")
        if self.objects < 0:
            raise InputError(f"--objects must be 0 (all) or positive, got {self.objects}")
        if self.poses < 0:
            raise InputError(f"--poses must be 0 (objects as modelled) or positive, got {self.poses}")
        from regiongrasp_cli.limits import check_seed, check_threads

        check_seed(self.seed)
        check_threads(self.threads)
        if not self.betas_std >= 0:
            raise InputError(f"--betas-std must be non-negative, got {self.betas_std}")
        if self.mesh_dir is not None and self.split is not None:
            raise InputError("--split picks library objects; it does not go with --mesh-dir")
        if self.mesh_dir is not None and self.families:
            raise InputError("--families picks library objects; it does not go with --mesh-dir")
        if self.mesh_dir is None and self.units is not None:
            raise InputError("--units goes with --mesh-dir (the library's objects are in metres)")
        out = Path(self.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out} exists and is not a folder")
        return parse_shard(self.shard)


@dataclass(frozen=True)
class SynthPlan:
    """A checked job: every object id of the run (all shards), this shard, the config and the
    manifest's `made` block."""

    job: SynthJob
    object_ids: list[str]
    shard: tuple[int, int]
    config: object
    made: dict = field(default_factory=dict)
    meshes: dict = field(default_factory=dict)  # with mesh_dir: {id: file} (`synth.meshdir.mesh_files`)

    @property
    def shard_objects(self) -> list[str]:
        """The ids this shard works on."""
        from regiongrasp_cli.synth.run import shard_objects

        return shard_objects(self.object_ids, self.shard)


def plan_job(job: SynthJob) -> SynthPlan:
    """Check `job` and set torch's threads; InputError for options or a split that do not work."""
    shard = job.check()

    import torch

    from regiongrasp_cli import __version__
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.fitting.optimise import OptimConfig
    from regiongrasp_cli.synth.synthesise import SynthConfig

    from regiongrasp_cli.objects.cache import objects_cache_dir

    objects_cache_dir()  # the geometry cache every object goes through: a bad setting fails before any work
    if job.threads is not None:
        torch.set_num_threads(job.threads)
    meshes = {}
    if job.mesh_dir is not None:
        from regiongrasp_cli.synth.meshdir import mesh_files

        meshes = mesh_files(job.mesh_dir, job.units or "m")
        ids, source = list(meshes), f"--mesh-dir {job.mesh_dir}"
    else:
        ids, source = library.object_ids(job.split or "train"), f"split {job.split or 'train'!r}"
    if job.objects:
        if job.objects > len(ids):
            raise InputError(f"--objects {job.objects}: {source} has only {len(ids)} objects")
        ids = ids[:job.objects]
    if job.families:
        ids = _of_families(ids, job.families)
    if job.poses:
        ids = posed_ids(ids, job.poses)
    config = SynthConfig(
        grasps_per_object=job.grasps_per_object, targets_per_object=job.targets_per_object,
        batch_size=job.batch_size, max_candidates_factor=job.max_candidates_factor, seed=job.seed,
        give_up_after=job.give_up_after,
        optim=OptimConfig() if job.steps is None else OptimConfig(steps=job.steps), betas_std=job.betas_std,
    )
    made = {"command": job.command, "split": None if job.mesh_dir else job.split or "train", "objects": ids,
            "poses": job.poses, "seed": job.seed, "version": __version__,
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    if job.mesh_dir is not None:
        made.update(mesh_dir=str(job.mesh_dir), units=job.units or "m")
    return SynthPlan(job, ids, shard, config, made, meshes)


def _of_families(ids: list[str], families: tuple[str, ...]) -> list[str]:
    """The ids of `families`, in order; InputError naming a family the library lacks."""
    from regiongrasp_cli.objects.library import all_families, parse_id

    known = all_families()
    unknown = [f for f in families if f not in known]
    if unknown:
        raise InputError(f"--families: no library family {unknown[0]!r} (known: {', '.join(known)})")
    kept = [i for i in ids if parse_id(i)[0] in families]
    if not kept:
        raise InputError(f"--families {','.join(families)}: none of the run's objects is of these families")
    return kept


def posed_ids(ids: list[str], poses: int) -> list[str]:
    """Each id replaced by its posed ids: [a, b], 2 -> [a@p0, a@p1, b@p0, b@p1]; sharding
    and resuming work on posed ids as on any."""
    from regiongrasp_cli.objects.library import POSE_MARK

    return [f"{oid}{POSE_MARK}{k}" for oid in ids for k in range(poses)]


def run_job(plan: SynthPlan, progress: Callable | None = None):
    """Synthesise the plan's shard into its folder (resumable); `synth.run.RunSummary`.
    progress(event, **info) as `synth.run.run_synth`; with a mesh folder first
    ("prepare", done=, total=) as each of the shard's meshes is made a solid."""
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.synth.run import run_synth

    out = Path(plan.job.out)
    if plan.job.mesh_dir is None:
        return run_synth(out, plan.object_ids, library.object_geometry, plan.config, shard=plan.shard,
                         made=plan.made, progress=progress)
    from regiongrasp_cli.synth.meshdir import MeshDir, manifest_objects

    meshes = MeshDir(plan.meshes, plan.job.units or "m")
    meshes.prepare(plan.shard_objects, out,
                   progress=(lambda done, total: progress("prepare", done=done, total=total)) if progress else None)
    return run_synth(out, plan.object_ids, meshes.geometry, plan.config, shard=plan.shard, made=plan.made,
                     progress=progress, manifest_extra=lambda: manifest_objects(out))


def summary_json(summary) -> dict:
    """A `synth.run.RunSummary` as the command's --json prints it."""
    return {"out": summary.out, "objects": summary.objects, "done_before": summary.done_before,
            "accepted": summary.accepted, "candidates": summary.candidates,
            "grasps_per_second": summary.grasps_per_second, "seconds": summary.seconds,
            "acceptance": summary.rates}
