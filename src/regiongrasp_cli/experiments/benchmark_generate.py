"""The benchmark's grasps: its objects and regions, its rows, and each row's generate folders.

Rows per weights file, in table order: the model's own samples, its screened samples
(`--oversample M` > 1), its refined grasps (`--refine`: the row above refined, grasp for
grasp), then its baselines (the region mask removed); with `--rotations K` each row has a twin
on the objects' K rotated copies right after it. Each (object, region) of a row is one
generate folder `ROW/<object>_r<region>`, of a twin `ROW-rotated/<object>_q<copy>_r<region>`
(protocol: `experiments.benchmark`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from itertools import chain
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.experiments.benchmark import SEED_STRIDE, BenchmarkOptions

ROTATION_STREAM = 0x526F74
"""Mixed into the rotated copies' seeds, so they share no stream with the latent noise."""


class RowSpec(NamedTuple):
    """One row to generate: its label, kind, weights index, region mask removed, folder name,
    and whether it holds the rotated copies' grasps."""

    label: str
    kind: str
    weights_index: int
    mask_region: bool
    name: str
    rotated: bool = False


@dataclass
class Generated:
    """What generating made: each row's folders (by folder name), each object's region anchors,
    the model rows' network seconds per region, the refinement seconds and the wall time."""

    folders: dict[str, list[Path]]
    regions: dict[str, list[int]]
    network_s: list[float]
    refine_s: float
    seconds: float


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


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in text)


def load_samplers(options: BenchmarkOptions) -> tuple[list[Path], list]:
    """The weights files (None: the bundled ones) and their samplers on the CPU; InputError when
    two sample the object differently (their rows could not share the objects)."""
    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.resources import default_weights_path

    weights = [Path(w) if w is not None else default_weights_path() for w in options.weights]
    samplers = [GraspSampler.load(w, device="cpu") for w in weights]
    m = samplers[0].config
    for w, s in zip(weights, samplers):
        c = s.config
        if (c.num_points, c.o_enc.num_patches, c.o_enc.patch_size) != (m.num_points, m.o_enc.num_patches, m.o_enc.patch_size):
            raise InputError(f"--weights {w.name} uses another object sampling than {weights[0].name}; benchmark them apart")
    return weights, samplers


def row_specs(options: BenchmarkOptions, weights: list[Path], refine: bool) -> list[RowSpec]:
    """The rows: each weights file, its screened and refined grasps, then its baselines. Labels
    and folder names stay unique."""
    specs = []
    for i, w in enumerate(weights):
        stem = w.stem + (" (bundled)" if options.weights[i] is None else "")
        if len(weights) > 1:
            stem = f"{i + 1}: {stem}"
        specs.append(RowSpec(stem, "model", i, False, _slug(f"{i + 1}-{w.stem}")))
        if options.oversample > 1:
            specs.append(RowSpec(f"{stem}, screened x{options.oversample}", "screened", i, False,
                                 _slug(f"{i + 1}-{w.stem}-screened")))
        if refine:  # refines the grasps of the row above it (screened when there is that row)
            screened = f", screened x{options.oversample}" if options.oversample > 1 else ""
            specs.append(RowSpec(f"{stem}{screened}, refined", "refined", i, False, _slug(f"{i + 1}-{w.stem}-refined")))
        for b in options.baselines:
            specs.append(RowSpec(f"{stem}, region mask removed", "baseline", i, True, _slug(f"{i + 1}-{w.stem}-{b}")))
    if options.rotations:  # each row's twin on the rotated copies, right after it
        twins = [s._replace(label=f"{s.label}, rotated x{options.rotations}", name=f"{s.name}-rotated", rotated=True)
                 for s in specs]
        specs = [s for pair in zip(specs, twins) for s in pair]
    return specs


def object_rotations(options: BenchmarkOptions, index: int) -> np.ndarray:
    """(K, 3, 3) float64: the `--rotations` of object `index`, uniform over SO(3), from its own
    seeded stream (copy k is the same whatever K)."""
    import torch

    from regiongrasp_cli.ops.rotations import random_rotations

    seed = int(np.random.SeedSequence([options.seed, index, ROTATION_STREAM]).generate_state(1)[0])
    g = torch.Generator().manual_seed(seed)
    return np.stack([random_rotations(1, g)[0].double().numpy() for _ in range(options.rotations)]) \
        if options.rotations else np.zeros((0, 3, 3))


def rotated_object(obj, rot: np.ndarray, copy: int):
    """A prepared object (`points.prepare.ObjectInput`) turned by rot (3, 3) about its points'
    mean and resampled as it was (seed 0, the same N, G and S)."""
    from regiongrasp_cli.points.prepare import prepare_object

    mesh = obj.mesh
    centre = obj.frame.offset / mesh.scale  # file units
    turned = replace(mesh, vertices=(mesh.vertices - centre) @ rot.T + centre,
                     path=mesh.path.with_name(f"{mesh.path.stem}_q{copy}{mesh.path.suffix}"))
    return prepare_object(turned, num_points=len(obj.sample.points), seed=0, num_patches=len(obj.center_idx),
                          patch_size=obj.patch_idx.shape[1])


def generate_rows(
    options: BenchmarkOptions,
    object_ids: list[str],
    samplers: list,
    refiners: list,
    specs: list[RowSpec],
    work: Path,
    progress: Callable[[str, int, int], None] | None = None,
) -> Generated:
    """Write every row's generate folders under work/<row name>/ (existing folders); progress
    ("generating", runs done, runs in all) after each folder."""
    from regiongrasp_cli.experiments.dataset import library_object
    from regiongrasp_cli.grasps.generate import GenerateOptions, grasp_set_for
    from regiongrasp_cli.rundir.write import write_run
    from regiongrasp_cli.points.crop import region_within_reach
    from regiongrasp_cli.points.region import select_region

    m = samplers[0].config
    upright = [s for s in specs if not s.rotated]
    turned = [s for s in specs if s.rotated]
    total_runs = len(object_ids) * options.regions * (len(upright) + options.rotations * len(turned))
    done = 0
    folders: dict[str, list[Path]] = {spec.name: [] for spec in specs}
    regions: dict[str, list[int]] = {}
    network_s, refine_s = [], 0.0
    sampled = {}  # weights index -> the model row's grasps of this object and region
    t_gen = time.perf_counter()
    for i, oid in enumerate(object_ids):
        obj = library_object(oid, num_points=m.num_points, num_patches=m.o_enc.num_patches,
                             patch_size=m.o_enc.patch_size)
        anchors = region_anchors(obj.sample.points, options.regions)
        regions[oid] = anchors.tolist()
        centre = obj.frame.offset  # the rotated copies turn about it, their regions with them
        copies = chain([(obj, None, upright, 0)],  # built one at a time, as the loop reaches them
                       ((rotated_object(obj, rot, q), rot, turned, q)
                        for q, rot in enumerate(object_rotations(options, i), start=1)))
        for variant, rot, variant_specs, q in copies:
            for j, anchor in enumerate(anchors):
                at = obj.sample.points[anchor] if rot is None else (obj.sample.points[anchor] - centre) @ rot.T + centre
                region = select_region(variant, center=tuple(float(x) for x in at), region_size=options.region_size)
                seed = options.seed + SEED_STRIDE * i + j
                for label, kind, wi, mask, name, _ in variant_specs:
                    tag = {"benchmark": {"object_id": oid, "region": j, "row": label, **({"copy": q} if q else {})}}
                    if kind == "refined":  # the model row's hands (listed just before): paired rows
                        grasps = refiners[wi](sampled[wi])
                        grasps = replace(grasps, meta={**grasps.meta, **tag})
                        refine_s += grasps.meta["timing_s"]["refine"]
                    else:
                        gen = GenerateOptions(num_grasps=options.samples, seed=seed, region_size=options.region_size,
                                              mask_region=mask, extra_meta=tag,
                                              oversample=options.oversample if kind == "screened" else 1,
                                              command=f"regiongrasp metrics --benchmark {options.split}")
                        near, near_region = (variant, region) if mask else region_within_reach(variant, region, gen.reach_m)
                        grasps = grasp_set_for(samplers[wi], near, near_region, gen, seed)
                    if kind == "model" and not q:
                        network_s.append(grasps.meta["timing_s"]["network"])
                    if kind in ("model", "screened"):  # the refined row refines the last of these
                        sampled[wi] = grasps
                    folders[name].append(write_run(grasps.run_content(), work / name / (f"{oid}_q{q}_r{j}" if q else f"{oid}_r{j}")))
                    done += 1
                    if progress:
                        progress("generating", done, total_runs)
    return Generated(folders, regions, network_s, refine_s, time.perf_counter() - t_gen)
