"""Test-time refinement of sampled grasps: a few dozen Adam steps on the synthesiser's energy.

Shape letters: K grasps, V hand vertices, N object points, P region points.

The sampled hands are the start of `synth.optimise.optimise_grasps` on the synthesiser's own
energy (`synth.energies.grasp_energy`: penetration both ways, finger pads onto the surface,
thumb pulp onto a target, force closure, joint limits, pose prior, finger self-penetration),
with three choices of its inputs that make it a refinement rather than a new synthesis:

- thumb target: per grasp, the region point (of the resampled cloud) nearest to the sampled
  hand's thumb-pulp centroid, with that point's outward normal. The thumb is held in the
  region without pulling every grasp onto the region's centre (the samples stay diverse);
- pose prior: the sampled hand pose itself (the network's pose is the prior, not the
  synthesiser's grasp-type pre-shapes), at `prior` weight;
- the hand shape (betas) stays as sampled.

Everything runs in the model frame (metres, the resampled points' mean at the origin) on the
object's mesh in that frame; the object's signed distance is the synthesiser's grid
(`objects.sdf.build_sdf_grid`, built by `synth.scene.Scene.from_arrays`). As in synthesis, each
hand keeps the lowest-energy parameters seen, so refinement never raises a hand's energy.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.grasps.result import GraspSet
from regiongrasp_cli.synth.energies import EnergyWeights
from regiongrasp_cli.synth.optimise import OptimConfig

DEFAULT_STEPS = 40


def _default_weights() -> EnergyWeights:
    # Synthesis weights with penetration, pad contact and thumb target each about 3x, and a
    # pose prior 50x that holds the hand near the sampled pose (the synthesiser's prior is a
    # loose pull to a pre-shape). Chosen on the mug, 20 grasps, 40 steps (IV, depth, region
    # contact measured with metrics.grasp): synthesis weights left IV at 4.5 cm^3 (sampled
    # 8.9); penetration alone at 1000 gave 1.7 cm^3 but pushed thumbs off (region contact 75
    # -> 50 %); these give 2.6 cm^3 with region contact at the sampled level.
    return EnergyWeights(prior=1.0, pen_hand=1000.0, pen_object=1000.0, contact=500.0, thumb=1000.0)


@dataclass(frozen=True)
class RefineConfig:
    """steps : Adam steps (0 refines nothing); weights : the energy's weights; lr_* : learning
    rates (radians, metres, radians per step) of the optimiser, cosine-decayed."""

    steps: int = DEFAULT_STEPS
    weights: EnergyWeights = field(default_factory=_default_weights)
    lr_rot: float = 0.02
    lr_transl: float = 0.004
    lr_pose: float = 0.05

    def __post_init__(self) -> None:
        if self.steps < 0:
            raise InputError(f"--refine-steps must be 0 or more, got {self.steps}")

    def optim(self) -> OptimConfig:
        return OptimConfig(steps=self.steps, lr_rot=self.lr_rot, lr_transl=self.lr_transl, lr_pose=self.lr_pose)


@dataclass(frozen=True, eq=False)
class Refinement:
    """What a refinement did. energy_before / energy_after : (K,) total energy at the sampled
    and at the refined parameters; terms_before / terms_after : name -> (K,) unweighted
    terms; target_ids : (K,) the thumb target of each grasp (indices into the N points);
    seconds : wall time (scene build included); scene_seconds : of which building the SDF."""

    energy_before: np.ndarray
    energy_after: np.ndarray
    terms_before: dict
    terms_after: dict
    target_ids: np.ndarray
    steps: int
    seconds: float
    scene_seconds: float

    def summary(self) -> dict:
        """JSON-ready figures for grasps.json: means over the grasps."""
        mean = lambda x: float(np.mean(x))  # noqa: E731
        return {
            "steps": self.steps,
            "seconds": round(self.seconds, 3),
            "energy_mean_before": mean(self.energy_before),
            "energy_mean_after": mean(self.energy_after),
            "terms_mean_before": {k: mean(v) for k, v in self.terms_before.items()},
            "terms_mean_after": {k: mean(v) for k, v in self.terms_after.items()},
        }


def object_scene(grasps: GraspSet):
    """The synthesiser's scene (SDF grid, penetration points, centre) of a run's object, in
    the model frame. Raises InputError for a point cloud (no surface to refine against)."""
    from regiongrasp_cli.synth.scene import Scene

    obj = grasps.obj
    if obj.mesh.is_point_cloud:
        raise InputError("--refine needs a triangle mesh; the object is a point cloud")
    vertices = obj.mesh.vertices_m - obj.frame.offset
    return Scene.from_arrays(obj.mesh.path.stem, vertices, obj.mesh.faces, obj.points_model, obj.sample.normals)


def thumb_targets(pulp_centres: np.ndarray, points: np.ndarray, region_ids: np.ndarray) -> np.ndarray:
    """Per grasp, the region point nearest to its pulp centroid.

    pulp_centres (K, 3); points (N, 3); region_ids (P,) -> (K,) indices into N.
    """
    region_ids = np.asarray(region_ids, dtype=np.int64)
    d = np.linalg.norm(pulp_centres[:, None, :] - points[region_ids][None], axis=-1)  # (K, P)
    return region_ids[d.argmin(1)]


def refine_grasps(grasps: GraspSet, hand=None, config: RefineConfig = RefineConfig(), scene=None
                  ) -> tuple[GraspSet, Refinement]:
    """Refine every grasp of `grasps`; returns the refined set (its `unrefined` holds the input)
    and what the refinement did.

    hand : a `synth.hand.SynthHand` for the grasps' hand asset (built from the open hand when
    None); scene : a `synth.scene.Scene` of the object in the model frame (built when None).
    """
    import torch

    from regiongrasp_cli.synth.optimise import evaluate, optimise_grasps

    t0 = time.perf_counter()
    if hand is None:
        from regiongrasp_cli.hand import load_hand
        from regiongrasp_cli.synth.hand import SynthHand

        hand = SynthHand.from_asset(load_hand("open"))
    if hand.hand_id != grasps.hand_id:
        raise InputError(f"refinement hand {hand.hand_id!r} does not match the grasps' hand {grasps.hand_id!r}")
    if scene is None:
        scene = object_scene(grasps)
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

    with torch.no_grad():
        before = evaluate(hand, scene, axis_angle_to_matrix(go), hp, tr, target, normal, hp, weights, betas)
    res = optimise_grasps(hand, scene, go, hp, tr, target, normal, hp, weights, config.optim(), betas=betas)
    with torch.no_grad():
        out = hand.model(global_orient=res.global_orient, hand_pose=res.hand_pose, betas=betas, transl=res.transl)
    refined = replace(
        grasps,
        global_orient=res.global_orient.numpy().astype(np.float32),
        hand_pose=res.hand_pose.numpy().astype(np.float32),
        transl=res.transl.numpy().astype(np.float32),
        vertices=out.vertices.numpy().astype(np.float32),
        metrics=[],
        unrefined=grasps,
    )
    info = Refinement(
        energy_before=before.total.numpy(),
        energy_after=res.energy.numpy(),
        terms_before={k: v.numpy() for k, v in before.terms.items()},
        terms_after={k: v.numpy() for k, v in res.terms.items()},
        target_ids=tid,
        steps=config.steps,
        seconds=time.perf_counter() - t0,
        scene_seconds=scene_s,
    )
    meta = dict(refined.meta)
    meta["refine"] = info.summary()
    meta.setdefault("timing_s", {})
    meta["timing_s"] = {**meta["timing_s"], "refine": round(info.seconds, 4)}
    return replace(refined, meta=meta), info
