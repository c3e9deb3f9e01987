"""Test-time refinement of sampled grasps: push deep hands out, then a few dozen Adam steps
on the synthesiser's energy that close the hand back onto the surface.

Shape letters: K grasps, V hand vertices, Q queried hand vertices, N object points,
P region points.

Two phases:

1. push-out (translation only, no hand-model evaluation): a hand with vertices deeper than
   `push_tolerance_m` inside the object is moved along the depth-weighted mean outward normal
   of its penetrating vertices (the SDF grid's gradient) by its deepest vertex's depth, a few
   times, until no vertex is deeper than the tolerance (`grasps.pushout`). The network often places
   the hand 1-3 cm inside a bottle or box; an optimiser started there spends its steps (and
   its momentum) pushing the hand out and overshoots, leaving it centimetres off the object.
2. the energy phase: `fitting.optimise.optimise_grasps` on the synthesiser's energy
   (`fitting.energies.grasp_energy`: penetration both ways, finger pads onto the surface,
   thumb pulp onto a target, force closure, joint limits, pose prior, finger self-penetration)
   plus its `segments` term: every hand segment (palm, phalanges) within reach of the surface
   (`segment_reach_m`) is pulled until it touches, so a hand pushed out closes its fingers
   back onto the object.
   Inputs chosen to make it a refinement rather than a new synthesis:
   - thumb target: per grasp, the region point (of the resampled cloud) nearest to the
     sampled hand's thumb-pulp centroid, with its outward normal. The thumb is held in the
     region without pulling every grasp onto the region's centre (the samples stay diverse);
   - pose prior: the sampled hand pose itself, at `prior` weight;
   - the hand shape (betas) stays as sampled.

A hand whose thumb pulp was within `tolerances.CONTACT_M` of its target and would end
farther is returned as sampled too, and so (`keep_screened`) is a hand that passes
generate's screen (`grasps.screen.passing`, force closure included, on the resampled cloud)
and would fail it refined: the energy's contact terms pull pads onto the surface without
asking whether the contacts still oppose, and without this rule the refined hands of the
benchmark lost force closure (test 91.5 -> 83.0 %, bundled v17).

The energy says "touching, not inside": inside counts as distance 0 for the contact terms and
is paid for by the penetration terms, and a hand floating off the object pays for every pad
and segment within reach. So, as in synthesis, each hand keeps the lowest-energy parameters
seen, and the sampled hand itself when nothing beat it: refinement never raises a hand's energy.

Everything runs in the model frame (metres, the resampled points' mean at the origin) on the
object's mesh in that frame; the object's signed distance is the synthesiser's grid
(`objects.sdf.build_sdf_grid`, built by `fitting.scene.Scene.from_arrays`), and object-into-hand
penetration is checked at `penetration_points` farthest-point samples of the resampled cloud
(more than the synthesiser's: a mug's 8 mm wall and handle slip between its 256).

Every setting (steps, learning rates, push-out, the energy's weights): configs/refine.toml.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from regiongrasp_cli.configs import toml_defaults
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.fitting.energies import EnergyWeights
from regiongrasp_cli.fitting.optimise import OptimConfig
from regiongrasp_cli.grasps.result import GraspSet


@dataclass(frozen=True)
@toml_defaults("refine")
class RefineConfig:
    """steps : Adam steps of the energy phase (0 refines nothing, the push-out included);
    weights : the energy's weights; lr_* : learning rates (radians, metres, radians per step)
    of the optimiser, cosine-decayed; push_tolerance_m : depth a hand may keep before the
    push-out moves it; push_iterations : push-out passes; penetration_points : object points
    for object-into-hand penetration; project_limits : joints kept within their anatomical
    limits at every step (hard bounds); keep_screened : a hand that passes the screen and
    would fail it refined is returned as sampled. Defaults: configs/refine.toml (its [weights] changes
    some of configs/fitting.toml's, and says how they were chosen)."""

    steps: int
    weights: EnergyWeights
    lr_rot: float
    lr_transl: float
    lr_pose: float
    push_tolerance_m: float
    push_iterations: int
    penetration_points: int
    project_limits: bool
    keep_screened: bool

    def __post_init__(self) -> None:
        if self.steps < 0:
            raise InputError(f"--refine-steps must be 0 or more, got {self.steps}")

    def optim(self) -> OptimConfig:
        return OptimConfig(steps=self.steps, lr_rot=self.lr_rot, lr_transl=self.lr_transl, lr_pose=self.lr_pose,
                           project_limits=self.project_limits)


@dataclass(frozen=True, eq=False)
class Refinement:
    """What a refinement did. energy_before / energy_after : (K,) total energy at the sampled
    and at the refined parameters; terms_before / terms_after : name -> (K,) unweighted
    terms; target_ids : (K,) the thumb target of each grasp (indices into the N points);
    push_m : (K,) how far the push-out moved each hand (0: it was not deeper than the
    tolerance); kept_sampled : (K,) bool, no step beat the sampled hand, or its thumb left
    the region, or it passed the screen and the refined hand did not (it is returned as
    sampled); screen_kept : (K,) bool, of those, the ones kept for the screen; seconds : wall time (scene build included);
    scene_seconds : of which building the SDF."""

    energy_before: np.ndarray
    energy_after: np.ndarray
    terms_before: dict
    terms_after: dict
    target_ids: np.ndarray
    push_m: np.ndarray
    kept_sampled: np.ndarray
    screen_kept: np.ndarray
    steps: int
    seconds: float
    scene_seconds: float

    def summary(self) -> dict:
        """JSON-ready figures for grasps.json: means over the grasps."""
        mean = lambda x: float(np.mean(x))  # noqa: E731
        return {
            "steps": self.steps,
            "seconds": round(self.seconds, 3),
            "pushed_out": int((self.push_m > 0).sum()),
            "push_mean_m": mean(self.push_m),
            "kept_sampled": int(self.kept_sampled.sum()),
            "kept_for_screen": int(self.screen_kept.sum()),
            "energy_mean_before": mean(self.energy_before),
            "energy_mean_after": mean(self.energy_after),
            "terms_mean_before": {k: mean(v) for k, v in self.terms_before.items()},
            "terms_mean_after": {k: mean(v) for k, v in self.terms_after.items()},
        }


def object_scene(grasps: GraspSet, penetration_points: int | None = None):
    """The fitting scene (SDF grid, `penetration_points` object points, centre) of a run's
    object, in the model frame (penetration_points None: `RefineConfig`'s). Raises InputError
    for a point cloud (no surface to refine against)."""
    from regiongrasp_cli.fitting.scene import Scene

    if penetration_points is None:
        penetration_points = RefineConfig().penetration_points

    obj = grasps.obj
    if obj.mesh.is_point_cloud:
        raise InputError("--refine needs a triangle mesh; the object is a point cloud")
    vertices = obj.mesh.vertices_m - obj.frame.offset
    return Scene.from_arrays(obj.mesh.path.stem, vertices, obj.mesh.faces, obj.points_model, obj.sample.normals,
                             penetration_points=penetration_points)


def thumb_targets(pulp_centres: np.ndarray, points: np.ndarray, region_ids: np.ndarray) -> np.ndarray:
    """Per grasp, the region point nearest to its pulp centroid.

    pulp_centres (K, 3); points (N, 3); region_ids (P,) -> (K,) indices into N.
    """
    region_ids = np.asarray(region_ids, dtype=np.int64)
    d = np.linalg.norm(pulp_centres[:, None, :] - points[region_ids][None], axis=-1)  # (K, P)
    return region_ids[d.argmin(1)]


def screen_passing(grasps: GraspSet, vertices: np.ndarray, probe_ids: np.ndarray | None = None) -> np.ndarray:
    """(K,) bool: which of K hands (vertices (K, V, 3), model frame) on the grasps' object
    and region pass generate's screen (`grasps.screen.passing`, force closure included);
    probe_ids: the vertices whose depth is checked (None: all)."""
    from regiongrasp_cli.grasps.screen import passing, screen_values

    obj = grasps.obj
    values = screen_values(vertices, grasps.vertex_sets["thumb_pulp"], obj.points_model, obj.sample.normals,
                           grasps.region.point_ids, probe_ids=probe_ids, faces=grasps.faces, closure=True)
    return passing(values)


def refine_grasps(grasps: GraspSet, hand=None, config: RefineConfig = RefineConfig(), scene=None,
                  on_step=None, probe_ids: np.ndarray | None = None) -> tuple[GraspSet, Refinement]:
    """Refine every grasp of `grasps`; returns the refined set (its `unrefined` holds the input)
    and what the refinement did.

    hand : a `fitting.hand.FitHand` for the grasps' hand asset (built from the open hand when
    None); scene : a `fitting.scene.Scene` of the object in the model frame (built when None);
    on_step(step, steps) : after each Adam step (`fitting.optimise.optimise_grasps`);
    probe_ids : the hand vertices whose depth the screen checks (`keep_screened`; generate
    passes the sampler's H-Enc points, as its screen does; None: all).
    """
    import torch

    from regiongrasp_cli.fitting.optimise import evaluate, optimise_grasps
    from regiongrasp_cli.grasps.pushout import push_out, sdf_query

    t0 = time.perf_counter()
    if hand is None:
        from regiongrasp_cli.fitting.hand import FitHand
        from regiongrasp_cli.hand import load_hand

        hand = FitHand.from_asset(load_hand("open"))
    if hand.hand_id != grasps.hand_id:
        raise InputError(f"refinement hand {hand.hand_id!r} does not match the grasps' hand {grasps.hand_id!r}")
    if scene is None:
        scene = object_scene(grasps, config.penetration_points)
    scene_s = time.perf_counter() - t0

    obj = grasps.obj
    points = obj.points_model.astype(np.float64)
    pulp = np.asarray(grasps.vertex_sets["thumb_pulp"], dtype=np.int64)
    tid = thumb_targets(grasps.vertices[:, pulp].mean(1), points, grasps.region.point_ids)
    f32 = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32)  # noqa: E731
    target, normal = f32(points[tid]), f32(obj.sample.normals[tid])
    go, hp, tr = f32(grasps.global_orient), f32(grasps.hand_pose), f32(grasps.transl)
    nb = hand.model.num_betas
    betas = f32(grasps.betas[:, :nb])
    weights = config.weights
    from regiongrasp_cli.ops.rotations import axis_angle_to_matrix

    rot0 = axis_angle_to_matrix(go)
    with torch.no_grad():
        before = evaluate(hand, scene, rot0, hp, tr, target, normal, hp, weights, betas)
        push = torch.zeros_like(tr)
        if config.steps > 0:
            push = push_out(f32(grasps.vertices)[:, hand.sets.query], sdf_query(scene.sdf), config.push_tolerance_m,
                            config.push_iterations)
    res = optimise_grasps(hand, scene, go, hp, tr + push, target, normal, hp, weights, config.optim(), betas=betas,
                          on_step=on_step)
    # The sampled hand is a candidate too: refinement never raises a hand's energy, and never
    # takes a thumb that is on the region off it (pulp centroid within the contact tolerance
    # of its target before, beyond it after: the other terms can outweigh the thumb's).
    from regiongrasp_cli.tolerances import CONTACT_M

    thumb_off = (before.terms["thumb"] <= CONTACT_M) & (res.terms["thumb"] > CONTACT_M)
    keep = (before.total <= res.energy) | thumb_off
    screen_kept = torch.zeros_like(keep)
    if config.keep_screened and config.steps > 0:
        with torch.no_grad():
            moved = hand.model(global_orient=res.global_orient, hand_pose=res.hand_pose, betas=betas,
                               transl=res.transl).vertices.numpy()
        candidates = np.flatnonzero(~keep.numpy())
        if len(candidates):
            was = screen_passing(grasps, grasps.vertices[candidates], probe_ids)
            now = screen_passing(grasps, moved[candidates], probe_ids)
            screen_kept[torch.as_tensor(candidates[was & ~now], dtype=torch.long)] = True
        keep = keep | screen_kept
    go_r = torch.where(keep[:, None], go, res.global_orient)
    hp_r = torch.where(keep[:, None], hp, res.hand_pose)
    tr_r = torch.where(keep[:, None], tr, res.transl)
    energy_after = torch.where(keep, before.total, res.energy)
    terms_after = {k: torch.where(keep, before.terms[k], v) for k, v in res.terms.items()}
    with torch.no_grad():
        out = hand.model(global_orient=go_r, hand_pose=hp_r, betas=betas, transl=tr_r)
    refined = replace(
        grasps,
        global_orient=go_r.numpy().astype(np.float32),
        hand_pose=hp_r.numpy().astype(np.float32),
        transl=tr_r.numpy().astype(np.float32),
        vertices=out.vertices.numpy().astype(np.float32),
        metrics=[],
        unrefined=grasps,
    )
    info = Refinement(
        energy_before=before.total.numpy(),
        energy_after=energy_after.numpy(),
        terms_before={k: v.numpy() for k, v in before.terms.items()},
        terms_after={k: v.numpy() for k, v in terms_after.items()},
        target_ids=tid,
        push_m=push.norm(dim=1).numpy(),
        kept_sampled=keep.numpy(),
        screen_kept=screen_kept.numpy(),
        steps=config.steps,
        seconds=time.perf_counter() - t0,
        scene_seconds=scene_s,
    )
    meta = dict(refined.meta)
    meta["refine"] = info.summary()
    meta.setdefault("timing_s", {})
    meta["timing_s"] = {**meta["timing_s"], "refine": round(info.seconds, 4)}
    return replace(refined, meta=meta), info
