"""Acceptance filters for synthesised grasps, every measured value kept.

Each grasp is re-measured from scratch with exact geometry (libigl signed distances on the
object mesh, winding-number volumes, pybullet), independently of the optimiser's SDF grid,
using the shared metric functions of `regiongrasp_cli.metrics` and `regiongrasp_cli.physics`.

Filters, in the order they are applied (a grasp that fails a cheap one is not sent to the
expensive ones; their values are then NaN and the grasp is rejected):

1. thumb:   strict region contact (`metrics.region_contact`): some thumb-pulp vertex within
            5 mm of the surface (or inside) whose nearest sample point is in the region.
2. fingers: at least `min_fingers` (2) of index, middle, ring, little in contact
            (`metrics.finger_contact`, 5 mm).
3. joints:  joint-limit violation (sum over joints and axes of the angle outside the
            anatomical ranges) at most `max_joint_violation_rad`.
4. self:    finger self-penetration (capsule overlap) at most `max_self_pen_m`.
5. depth:   penetration depth (deepest hand vertex inside the object) at most `max_depth_cm`.
6. volume:  interpenetration volume (1 mm grid, sealed hand) at most `max_volume_cm3`.
7. stable:  pybullet, hand static, object 1 kg, gravity along each of +-x, +-y, +-z in turn
            (`physics.Simulator.strict_displacement`, `sim_steps` steps each); the object
            counts as held along a direction when it moves less than `max_displacement_cm`;
            the grasp is stable when it is held along at least `min_held_directions` of six.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from regiongrasp_cli.tolerances import CONTACT_M

FILTER_NAMES = ("thumb", "fingers", "joints", "self", "depth", "volume", "stable")
OTHER_FINGERS = ("index", "middle", "ring", "little")


@dataclass(frozen=True)
class FilterConfig:
    """Thresholds, with the reasons for their values.

    max_depth_cm = 0.5: a fingertip pad is soft tissue that flattens by a few millimetres in
        a firm grip, so a rigid-hand model of a real grasp overlaps the object by about that
        much; 5 mm is also the contact tolerance every contact measure here uses
        (`contact_m`, `tolerances.CONTACT_M`), so a grasp
        may be as far inside as it may be outside. Deeper overlap is visible as a finger
        sunk into the object, and makes pybullet's penalty forces pin the object, which
        would let the stability test pass grasps that do not hold.
    max_volume_cm3 = 2.0: with five pads in contact each flattened by ~3 mm over ~1.5 x 1.5 cm
        the overlap is roughly 5 x 0.35 cm^3 ~ 1.8 cm^3; a palm or a phalanx sunk into the
        object adds several cm^3 at once, so 2 cm^3 separates the two.
    max_joint_violation_rad = 0.1: the optimiser's hinge allows small overshoot; 0.1 rad
        (6 degrees) in total over all joints is within the spread of measured ranges.
    max_self_pen_m = 0.005: finger capsules are approximate (radius 0.8 x median); a few mm of
        overlap is fingers touching side by side, more is fingers passing through each other.
    max_displacement_cm = 3.0: ObMan's "stable" bound for one direction over 0.15 s (free
        fall covers 10.7 cm in that time).
    min_held_directions = 4: the hand is static and rigid and applies no grip force, so
        when gravity pulls the object out through the hand's opening nothing but friction
        from resting contact holds it; DexGraspNet can require all six directions only
        because it squeezes the fingers into the object first. Measured here on the mug
        (16 optimised grasps): hands only touching one side hold 1-2 directions (gravity
        pushing the object into the palm), grasps that wrap the object hold 4-6. Four of
        six separates the two.
    sim_hand = "segments": pybullet gets the hand as one static concave mesh made of the
        convex hulls of its 16 skinning segments (vertices grouped by dominant joint), about
        900 triangles instead of 3196: measured 2-3x faster per grasp here, with the same
        held / not held outcome on most grasps; "mesh" uses the sealed hand mesh itself.
    sim_steps = 35: ObMan's 0.15 s per direction; a direction stops early once the object
        has moved `max_displacement_cm` (it has fallen). DexGraspNet's 1.7 s costs 11x more.
    """

    contact_m: float = CONTACT_M
    min_fingers: int = 2
    max_joint_violation_rad: float = 0.1
    max_self_pen_m: float = 0.005
    max_depth_cm: float = 0.5
    max_volume_cm3: float = 2.0
    max_displacement_cm: float = 3.0
    min_held_directions: int = 4
    sim_steps: int = 35
    sim_hand: str = "segments"


@dataclass(frozen=True)
class GraspQuality:
    """Measured values of one grasp (NaN when the filter was not reached) and the verdict.

    thumb_sd_mm: the closest thumb-pulp vertex's signed distance (mm, negative inside);
    thumb_region: 1 when strict region contact holds; cr: the paper's condition ratio;
    fingers: number of other fingers in contact; joint_violation_rad; self_pen_mm;
    depth_cm; volume_cm3; sim_held: gravity directions (of six) the object is held along;
    displacement_cm: the median over the six directions (a direction stopped early at
    `max_displacement_cm` reports what it had moved by then; a grasp that fails the
    stability test may have been simulated along fewer directions, see `stability`: then
    sim_held and the median count only those);
    passed: the first filter failed ("" when accepted).
    """

    thumb_sd_mm: float = math.nan
    thumb_region: float = math.nan
    cr: float = math.nan
    fingers: float = math.nan
    joint_violation_rad: float = math.nan
    self_pen_mm: float = math.nan
    depth_cm: float = math.nan
    volume_cm3: float = math.nan
    sim_held: float = math.nan
    displacement_cm: float = math.nan
    failed: str = ""

    @property
    def accepted(self) -> bool:
        return self.failed == ""

    def values(self) -> dict[str, float]:
        """The numeric fields, by name (the `q_<name>` columns of the dataset)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "failed"}


QUALITY_NAMES = tuple(f.name for f in fields(GraspQuality) if f.name != "failed")


def check_grasp(
    vertices: np.ndarray,
    joint_violation_rad: float,
    self_pen_m: float,
    scene,
    region_point_ids: np.ndarray,
    vertex_sets: dict,
    sealed_faces: np.ndarray,
    parts,
    config: FilterConfig = FilterConfig(),
    simulate: bool = True,
    segments: np.ndarray | None = None,
) -> GraspQuality:
    """Run the filters on one posed hand.

    vertices (V, 3) metres, object frame; joint_violation_rad, self_pen_m: from the hand
    module's measures at this pose; scene: `fitting.scene.Scene`; region_point_ids (P,) into
    scene.sample_points; vertex_sets: the asset's sets; sealed_faces (F', 3); parts: the
    object's convex parts (for pybullet); simulate False skips the stability filter (its
    values stay NaN and it counts as passed: for tests and quick looks, never for a dataset
    - `regiongrasp synth` always simulates).
    """
    from regiongrasp_cli import metrics
    from regiongrasp_cli.geometry.distance import signed_distance

    q: dict = {}
    sd = signed_distance(vertices, scene.vertices, scene.faces)  # (V,)
    pulp = np.asarray(vertex_sets["thumb_pulp"])
    tree = scene.sample_tree
    mask = np.zeros(len(scene.sample_points), dtype=bool)
    mask[np.asarray(region_point_ids)] = True
    q["thumb_sd_mm"] = float(sd[pulp].min() * 1000.0)
    ok = metrics.region_contact(vertices[pulp], sd[pulp], tree, mask, config.contact_m)
    q["thumb_region"] = float(ok)
    q["cr"] = metrics.condition_ratio(vertices[pulp], tree, mask)
    if not ok:
        return GraspQuality(**q, failed="thumb")
    groups = {f: vertex_sets[f"finger_{f}"] for f in OTHER_FINGERS}
    n = sum(metrics.finger_contact(sd, groups, config.contact_m).values())
    q["fingers"] = float(n)
    if n < config.min_fingers:
        return GraspQuality(**q, failed="fingers")
    q["joint_violation_rad"] = float(joint_violation_rad)
    if joint_violation_rad > config.max_joint_violation_rad:
        return GraspQuality(**q, failed="joints")
    q["self_pen_mm"] = float(self_pen_m * 1000.0)
    if self_pen_m > config.max_self_pen_m:
        return GraspQuality(**q, failed="self")
    q["depth_cm"] = metrics.penetration_depth(sd)
    if q["depth_cm"] > config.max_depth_cm:
        return GraspQuality(**q, failed="depth")
    q["volume_cm3"] = metrics.interpenetration_volume(vertices, sealed_faces, scene.vertices, scene.faces,
                                                      occupancy=scene.occupancy)
    if q["volume_cm3"] > config.max_volume_cm3:
        return GraspQuality(**q, failed="volume")
    if not simulate:
        return GraspQuality(**q)
    if config.sim_hand == "segments":
        sim_v, sim_f = segment_hulls(vertices, segments)
    else:
        sim_v, sim_f = vertices, sealed_faces
    per = stability(sim_v, sim_f, scene.object_id, parts, config)
    q["sim_held"] = float(sum(d < config.max_displacement_cm for d in per))
    q["displacement_cm"] = float(np.median(per)) if per else config_fail(config)
    # (a grasp the stability test gave up on early has these over the directions it ran; an
    # accepted grasp always has all six)
    if q["sim_held"] < config.min_held_directions:
        return GraspQuality(**q, failed="stable")
    return GraspQuality(**q)


def segment_hulls(vertices: np.ndarray, segments: np.ndarray, max_vertices: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """The hand as the union of its segments' convex hulls, as one triangle soup.

    vertices (V, 3); segments (V,) int labels -> (vertices (V', 3), faces (F', 3)). A hull
    with more than `max_vertices` vertices is capped (`geometry.hull.capped_hull_points`).
    """
    from regiongrasp_cli.geometry.hull import capped_hull_points, outward_hull

    vs, fs, off = [], [], 0
    for label in np.unique(segments):
        pts = vertices[segments == label]
        if len(pts) < 4:
            continue
        hv, faces = outward_hull(capped_hull_points(pts, max_vertices))
        vs.append(hv)
        fs.append(faces + off)
        off += len(hv)
    return np.concatenate(vs), np.concatenate(fs)


def config_fail(config: FilterConfig) -> float:
    from regiongrasp_cli.physics import SimSettings

    return SimSettings().fail_displacement_cm


def stability(vertices: np.ndarray, faces: np.ndarray, object_key: str, parts, config: FilterConfig) -> list[float]:
    """Object displacement (cm) under gravity along each of +-x, +-y, +-z, hand static
    (`physics.Simulator.strict_displacement`, `sim_steps` per direction, a direction stopped
    once the object has moved `max_displacement_cm`). [] when the simulation failed.

    The test stops as soon as so many directions have let the object go that fewer than
    `min_held_directions` could hold (the grasp fails whatever the rest do); then the list
    holds only the directions run. The verdict is the same as with all six."""
    from regiongrasp_cli.physics import SimSettings, get_simulator
    from regiongrasp_cli.physics.simulate import GRAVITY_DIRECTIONS

    sim = get_simulator(SimSettings(strict_steps=config.sim_steps, strict_stop_cm=config.max_displacement_cm,
                                    stable_cm=config.max_displacement_cm))
    res = sim.strict_displacement(vertices, faces, object_key, parts,
                                  max_unheld=len(GRAVITY_DIRECTIONS) - config.min_held_directions)
    return [] if res.failed else [float(v) for v in res.per_direction_cm.values()]


