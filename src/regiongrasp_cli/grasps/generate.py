"""`generate` end to end, as one library call:

    mesh -> N resampled points -> region (centre or vertex index) -> ConditionNet once ->
    M x K latent samples decoded in batches -> hand layer -> screen (the first K whose thumb
    is on the region, `grasps.screen`) -> (refinement) -> (best K of N) -> (MANO fitted to
    open-hand grasps, `grasps.to_mano`) -> metrics -> files

Refinement (`GenerateOptions.refine`, `grasps.refine`) runs in the model frame on each
object's mesh; ranking (`GenerateOptions.top_k`, `grasps.rank`) measures all N grasps and
keeps the K best by `metrics.score.quality_score`, in rank order.

Several meshes and several centres run in one call with the model loaded once.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from regiongrasp_cli import __version__
from regiongrasp_cli.errors import InputError, RegionGraspWarning
from regiongrasp_cli.grasps.result import GraspSet
from regiongrasp_cli.grasps.sampler import GraspSampler, SampledHands
from regiongrasp_cli.grasps.screen import DEFAULT_OVERSAMPLE, MAX_DEPTH_M, PUSH_OUT_M, REDRAWS
from regiongrasp_cli.points.crop import HAND_REACH_M

if TYPE_CHECKING:
    from regiongrasp_cli.grasps.refine import RefineConfig
    from regiongrasp_cli.mesh.load import LoadedMesh
    from regiongrasp_cli.metrics.options import MetricsOptions


@dataclass(frozen=True)
class RegionRequest:
    """One region to grasp: a centre in file coordinates, or a vertex index of the file."""

    center: tuple[float, float, float] | None = None
    point_index: int | None = None

    def label(self) -> str:
        if self.point_index is not None:
            return f"vertex {self.point_index}"
        return "centre " + ",".join(f"{v:.10g}" for v in self.center)


@dataclass(frozen=True)
class GenerateOptions:
    num_grasps: int = 20
    seed: int = 0
    region_size: int = 16
    units: str = "m"
    command: str = ""
    mask_region: bool = False  # the region-agnostic baseline
    extra_meta: dict = field(default_factory=dict)
    refine: "RefineConfig | None" = None  # test-time refinement; None: the sampled hands as they are
    top_k: int | None = None  # keep the best K of num_grasps; None: keep all
    rank_metrics: "MetricsOptions | None" = None  # how --top-k measures (default: MetricsOptions())
    oversample: int = DEFAULT_OVERSAMPLE  # decode oversample x num_grasps, keep num_grasps that pass `grasps.screen`; 1: all as decoded
    hold: bool = False  # keep grasps that pass the grip test first (`grasps.hold`)
    reach_m: float | None = HAND_REACH_M  # resample only the surface within this of the region (`points.crop`); None: the whole object


REDRAW_STREAM = 0x52647277
"""Mixed into the seeds of the screen's further rounds of draws (`redraw_seed`)."""


def redraw_seed(seed: int, round_: int) -> int:
    """The latent seed of the screen's further round `round_` (>= 1) of a run seeded `seed`."""
    return int(np.random.SeedSequence([int(seed), round_, REDRAW_STREAM]).generate_state(1)[0])


def round_draws(sampler: GraspSampler, obj, region, num: int, seed: int, round_: int) -> SampledHands:
    """Round `round_` of a run's draws, `num` of them: round 0 with the run's seed on the object
    as given; a further round r with `redraw_seed(seed, r)` on the object turned by
    `frames.redraw_turn` (the hands turned back)."""
    from regiongrasp_cli.grasps.frames import redraw_turn

    if round_ == 0:
        return sampler.sample(obj, region, num, seed=seed)
    return sampler.sample(obj, region, num, seed=redraw_seed(seed, round_), turn=redraw_turn(obj.points_model, round_))


def _subset(hands: SampledHands, ids: np.ndarray) -> SampledHands:
    return SampledHands(hands.rotmats[ids], hands.transl[ids], hands.betas[ids], hands.vertices[ids])


def _joined(a: SampledHands, b: SampledHands) -> SampledHands:
    return SampledHands(*(np.concatenate([x, y]) for x, y in zip(
        (a.rotmats, a.transl, a.betas, a.vertices), (b.rotmats, b.transl, b.betas, b.vertices))))


def hold_draws(sampler: GraspSampler, obj, region, num_grasps: int, oversample: int, seed: int) -> SampledHands:
    """--hold's oversample x N candidates (N = num_grasps): rounds of the screen's default
    oversample x N draws (`round_draws`: the object as given, then turned), the last one cut."""
    total = oversample * num_grasps
    per_round = min(DEFAULT_OVERSAMPLE, oversample) * num_grasps
    out = round_draws(sampler, obj, region, per_round, seed, 0)
    r = 0
    while len(out.vertices) < total:
        r += 1
        out = _joined(out, round_draws(sampler, obj, region, min(per_round, total - len(out.vertices)), seed, r))
    return out


def _screened(sampler: GraspSampler, sampled: SampledHands, obj, region, keep: int, seed: int,
              redraws: int = REDRAWS) -> tuple[SampledHands, dict]:
    """`keep` of the decoded hands by `grasps.screen` (draw order), and what the screen did.
    While fewer than `keep` have passed, up to `redraws` further rounds of as many draws as
    the first (seeded by `redraw_seed`, the object turned by `frames.redraw_turn`, within
    `limits.MAX_REDRAWN` draws in all) are decoded, appended and screened; once `keep` pass,
    the rounds stop when `keep` are preferred (`screen.preferred`) or `PREFER_REDRAWS`
    further rounds have been drawn in all. Still short of `keep` that pass, the first draws
    refused as sunk with the thumb on the region (as many as two rounds have, at most) are
    pushed out (`pushed_out`) and their copies, appended after all draws, screened too, a
    few at a time until enough pass."""
    from regiongrasp_cli.grasps.pushout import pushed_out
    from regiongrasp_cli.grasps.screen import MIN_CR, PREFER_REDRAWS, screen_hands
    from regiongrasp_cli.limits import MAX_REDRAWN

    asset = sampler.asset
    screen_s = decode_s = push_s = 0.0
    per_round = len(sampled.vertices)
    rounds, result = 0, None

    def screened(hands, done, fill_up):
        return screen_hands(hands.vertices, asset.vertex_sets["thumb_pulp"], obj.points_model, obj.sample.normals,
                            region.point_ids, keep, sampler.hand_point_idx, np.asarray(asset.faces), closure=True,
                            done=done, fill_up=fill_up)

    while True:
        last = rounds >= redraws or len(sampled.vertices) + per_round > MAX_REDRAWN
        start = time.perf_counter()
        result = screened(sampled, None if result is None else result.values, last and PUSH_OUT_M <= 0)
        screen_s += time.perf_counter() - start
        if result.preferred >= keep or (result.accepted >= keep and rounds >= PREFER_REDRAWS) or last:
            break
        rounds += 1
        start = time.perf_counter()
        sampled = _joined(sampled, round_draws(sampler, obj, region, per_round, seed, rounds))
        decode_s += time.perf_counter() - start
    drawn = len(sampled.vertices)
    source = np.zeros(0, np.int64)  # the draw each pushed copy (index drawn + j) was pushed from
    if result.accepted < keep and PUSH_OUT_M > 0:
        v = result.values
        sunk = np.flatnonzero((v.depth > MAX_DEPTH_M) & (v.cr >= MIN_CR))[:2 * per_round]  # two rounds' worth at most
        step = 4 * keep  # pushed and screened a few at a time, in draw order, until enough pass
        for lo in range(0, max(len(sunk), 1), step):  # at least once: the last call fills up
            start = time.perf_counter()
            ids = sunk[lo:lo + step]
            copies = pushed_out(_subset(sampled, ids), obj, sampler.hand_point_idx)
            moved = np.flatnonzero(np.any(copies.transl != sampled.transl[ids], axis=1))
            sampled, source = _joined(sampled, _subset(copies, moved)), np.concatenate([source, ids[moved]])
            push_s += time.perf_counter() - start
            start = time.perf_counter()
            result = screened(sampled, result.values, lo + step >= len(sunk))
            screen_s += time.perf_counter() - start
            if result.accepted >= keep:
                break
    kept = result.kept
    out = SampledHands(sampled.rotmats[kept], sampled.transl[kept], sampled.betas[kept], sampled.vertices[kept])
    copy = kept >= drawn
    kept = kept.copy()
    kept[copy] = source[kept[copy] - drawn]  # a pushed copy is named by the draw it was pushed from
    eps = result.values.epsilon
    meta = {"drawn": drawn, "redraws": rounds,
            **({"pushed_out": {"tried": len(source), "kept": np.flatnonzero(copy).tolist()}} if len(source) else {}),
            "checked": int(np.isfinite(result.values.cr).sum()),
            **({} if eps is None else {"closure_checked": int(np.isfinite(eps).sum())}),
            "kept_passing": result.accepted,
            "kept_preferred": result.preferred,
            "sample_index": kept.tolist(),
            "timing_s": {"screen": round(screen_s, 4), **({"redraw": round(decode_s, 4)} if rounds else {}),
                         **({"push_out": round(push_s, 4)} if push_s else {})}}
    return out, meta


def hands_grasp_set(sampler: GraspSampler, obj, region, sampled: SampledHands, meta: dict | None = None) -> GraspSet:
    """The decoded hands of one object and region as a `GraspSet` (the files' float32
    parameters and vertices, model frame)."""
    global_orient, hand_pose = sampled.axis_angle()
    asset = sampler.asset
    return GraspSet(
        obj=obj,
        region=region,
        hand_id=asset.hand_id,
        global_orient=global_orient,
        hand_pose=hand_pose,
        betas=sampled.betas,
        transl=sampled.transl.astype(np.float32),
        vertices=sampled.vertices.astype(np.float32),
        faces=np.asarray(asset.faces),
        sealed_faces=np.asarray(asset.sealed_faces),
        vertex_sets={k: np.asarray(v) for k, v in asset.vertex_sets.items()},
        meta={} if meta is None else meta,
    )


def grasp_set_for(
    sampler: GraspSampler,
    obj,
    region,
    options: GenerateOptions,
    seed: int,
    refine: Callable[[GraspSet], GraspSet] | None = None,
    measure: Callable[[GraspSet], list[dict]] | None = None,
    to_mano: Callable[[GraspSet], GraspSet] | None = None,
    progress: Callable[..., None] | None = None,
) -> GraspSet:
    """Sample, (refine), (rank), (fit MANO), (measure) the grasps of one object and one region.
    to_mano: the fit of `sampler.fit_to` (`grasps.to_mano.ManoFitter`); None builds it when
    the sampler has one. progress(stage, done, total, note): "grip-testing" (held of -n) after
    each grip test of `options.hold`."""
    start = time.perf_counter()
    # The region-agnostic baseline (mask_region) knows no region, so it is not screened either.
    oversample = 1 if options.mask_region else options.oversample
    hold = options.hold and not options.mask_region
    if hold:
        from regiongrasp_cli.grasps.hold import check_hold_object, held_hands

        _check_hold_hand(sampler)
        check_hold_object(obj)  # before sampling: a point cloud is refused at once
        sampled = hold_draws(sampler, obj, region, options.num_grasps, oversample, seed)
    else:
        sampled = sampler.sample(obj, region, options.num_grasps * oversample, seed=seed, mask_region=options.mask_region)
    network_s = time.perf_counter() - start
    screen_meta = {}
    if hold:
        on_test = (lambda held, keep, note: progress("grip-testing", held, keep, note)) if progress else None
        sampled, screen_meta = held_hands(sampled, obj, region, sampler.asset, options.num_grasps,
                                          sampler.hand_point_idx, lambda hands: hands_grasp_set(sampler, obj, region, hands),
                                          on_test=on_test)
    elif oversample > 1:
        sampled, screen_meta = _screened(sampler, sampled, obj, region, options.num_grasps, seed)
    grasps = hands_grasp_set(sampler, obj, region, sampled, {
        "tool": "regiongrasp",
        "version": __version__,
        "command": options.command,
        "seed": seed,
        "num_grasps": options.num_grasps,
        "weights": {k: sampler.metadata.get(k, "") for k in ("version", "hand_id", "dataset_hash", "step")},
        "timing_s": {"network": round(network_s, 4), **screen_meta.pop("timing_s", {})},
        **({"screen": screen_meta} if screen_meta else {}),
        **options.extra_meta,
    })
    if refine is not None:
        grasps = refine(grasps)
    if options.top_k is not None:
        from regiongrasp_cli.grasps.rank import select_top_k
        from regiongrasp_cli.metrics.options import MetricsOptions

        start = time.perf_counter()
        grasps = select_top_k(grasps, options.top_k, options.rank_metrics or MetricsOptions(seed=options.seed))
        grasps = replace(grasps, meta={**grasps.meta, "timing_s": {**grasps.meta["timing_s"],
                                                                   "rank": round(time.perf_counter() - start, 4)}})
    if to_mano is None and sampler.fit_to is not None:
        to_mano = mano_fitter(sampler)
    if to_mano is not None:
        grasps = to_mano(grasps)
    if measure is not None:
        grasps = replace(grasps, metrics=measure(grasps))
    return grasps


def generate(
    meshes: Sequence["str | Path | LoadedMesh"],
    regions: Sequence[RegionRequest],
    sampler: GraspSampler,
    options: GenerateOptions = GenerateOptions(),
    refine: Callable[[GraspSet], GraspSet] | None = None,
    measure: Callable[[GraspSet], list[dict]] | None = None,
    on_result: Callable[[Path, RegionRequest, GraspSet], None] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[tuple[Path, RegionRequest, GraspSet]]:
    """Grasps for every (mesh, region) pair. A mesh is a file path or an already loaded
    `mesh.load.LoadedMesh` (`mesh_from_arrays`: the Python API's arrays; `options.units` then
    unused); each result names it by its path. Each run gets its own seed (seed + run index),
    so adding a mesh does not change the grasps of the others' earlier runs.
    progress(stage, done, total[, note]): "refining" after each step of `options.refine`'s
    refinement, "grip-testing" after each grip test of `options.hold`."""
    from regiongrasp_cli.mesh.load import LoadedMesh
    from regiongrasp_cli.points.crop import region_within_reach
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    if not meshes:
        raise InputError("give at least one mesh")
    if not regions:
        raise InputError("give a region: --center, --point-index or --centers-csv")
    from regiongrasp_cli.grasps.rank import check_top_k

    check_top_k(options.top_k, options.num_grasps)
    if options.oversample < 1:
        raise InputError(f"--oversample must be at least 1, got {options.oversample}")
    if options.hold:
        _check_hold_hand(sampler)
    m = sampler.config
    # Load, resample and place every region first: bad input fails before any output exists.
    jobs = []
    for mesh in meshes:
        source = mesh if isinstance(mesh, LoadedMesh) else Path(mesh)
        obj = prepare_object(source, units=options.units, num_points=m.num_points, seed=options.seed,
                             num_patches=m.o_enc.num_patches, patch_size=m.o_enc.patch_size)
        path = obj.mesh.path
        if options.refine is not None and obj.mesh.is_point_cloud:
            raise InputError(f"{path.name}: --refine needs a triangle mesh, this is a point cloud")
        if options.hold and obj.mesh.is_point_cloud:
            raise InputError(f"{path.name}: --hold needs a triangle mesh, this is a point cloud")
        for request in regions:
            try:
                region = select_region(obj, center=request.center, point_index=request.point_index,
                                       region_size=options.region_size)
            except InputError as exc:
                raise InputError(f"{path.name}, {request.label()}: {exc}") from None
            jobs.append((path, request, *region_within_reach(obj, region, options.reach_m, seed=options.seed)))
    if refine is None and options.refine is not None:
        on_step = (lambda done, total: progress("refining", done, total)) if progress else None
        refine = refiner(sampler, options.refine, on_step)
    to_mano = mano_fitter(sampler) if sampler.fit_to is not None else None
    results = []
    for run, (mesh, request, obj, region) in enumerate(jobs):
        grasps = grasp_set_for(sampler, obj, region, options, options.seed + run, refine, measure, to_mano, progress)
        _warn_if_screen_fell_short(grasps.meta.get("screen"), options.num_grasps, f"{mesh.name}, {request.label()}")
        results.append((mesh, request, grasps))
        if on_result is not None:
            on_result(mesh, request, grasps)
    return results


def _check_hold_hand(sampler: GraspSampler) -> None:
    """--hold grip-tests the open hand (as the metrics do): refuse weights for another hand."""
    if not sampler.asset.hand_id.startswith("open-hand"):
        raise InputError(f"--hold needs weights for the open hand (the grip test's hand); these are for "
                         f"'{sampler.asset.hand_id}'")


def _warn_if_screen_fell_short(screen: dict | None, wanted: int, where: str) -> None:
    """A RegionGraspWarning when fewer than `wanted` draws passed the screen: the rest of the
    run's grasps are the closest failures, which a user should know without reading grasps.json."""
    if screen is not None and "grip" in screen:
        if screen["grip"]["held"] < wanted:
            warnings.warn(f"{where}: {screen['grip']['held']} of the {wanted} grasps held in the grip test "
                          f"({screen['grip']['tested']} tested of {screen['drawn']} drawn); the others follow them "
                          "(grasps.json 'screen'; a larger --oversample draws more)", RegionGraspWarning, stacklevel=3)
        return
    if screen is None or screen["kept_passing"] >= wanted:
        return
    warnings.warn(f"{where}: {screen['kept_passing']} of the {wanted} grasps passed the screen ({screen['drawn']} "
                  f"drawn); the other {wanted - screen['kept_passing']} are the closest of the rest (grasps.json "
                  "'screen'; a larger --oversample draws more)", RegionGraspWarning, stacklevel=3)


def refiner(sampler: GraspSampler, config: "RefineConfig",
            on_step: Callable[[int, int], None] | None = None) -> Callable[[GraspSet], GraspSet]:
    """A refine step for `grasp_set_for`: the fitting hand built once for the sampler's
    hand asset, each object's scene (SDF grid) once for its consecutive regions;
    on_step(step, steps) after each Adam step of each run."""
    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.grasps.refine import object_scene, refine_grasps

    hand = FitHand.from_asset(sampler.asset)
    # The last object and its scene: callers run an object's regions one after another. Held
    # by identity, not id(): the benchmark drops each object after its regions, and a later
    # object may get the same id and, keyed by id, would be refined against the wrong SDF.
    last: list = [None, None]

    def refine(grasps: GraspSet) -> GraspSet:
        scene_s = 0.0
        if last[0] is not grasps.obj:
            start = time.perf_counter()
            last[:] = [grasps.obj, object_scene(grasps, config.penetration_points)]
            scene_s = time.perf_counter() - start
        refined, _ = refine_grasps(grasps, hand, config, scene=last[1], on_step=on_step,
                                   probe_ids=sampler.hand_point_idx)
        timing = {**refined.meta["timing_s"], "refine_sdf": round(scene_s, 4)}
        return replace(refined, meta={**refined.meta, "timing_s": timing})

    return refine


def mano_fitter(sampler: GraspSampler) -> Callable[[GraspSet], GraspSet]:
    """The step that fits the sampler's `fit_to` (MANO) to its open-hand grasps (`grasps.to_mano`)."""
    from regiongrasp_cli.grasps.to_mano import ManoFitter

    return ManoFitter(sampler.asset, sampler.fit_to)
