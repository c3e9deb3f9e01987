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
7. closure: force closure (`physics.closure`, `synth.holding`): the Ferrari-Canny epsilon of
            the hand's contacts (vertices within 3 mm of the surface or inside, mu 0.5,
            8-sided friction pyramids, at most 64 contacts) above `min_epsilon`.
8. grip:    the articulated grip test (`physics.grip`): the fingers squeeze 0.15 rad
            under 0.3 N m torque limits, effective friction 0.8, gravity along each of
            +-x, +-y, +-z in turn; a direction is held when the object moves < 2 cm; the
            grasp passes when held along `min_grip_directions` (all six) with the largest
            displacement under `max_grip_cm` (1.5 cm, a margin below the 2 cm of "held").
            The expensive one (0.3-2 s a grasp), last; it stops at the first direction that
            drops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from regiongrasp_cli.tolerances import CONTACT_M

FILTER_NAMES = ("thumb", "fingers", "joints", "self", "depth", "volume", "closure", "grip")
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
        would let a physics test pass grasps that do not hold.
    max_volume_cm3 = 2.0: with five pads in contact each flattened by ~3 mm over ~1.5 x 1.5 cm
        the overlap is roughly 5 x 0.35 cm^3 ~ 1.8 cm^3; a palm or a phalanx sunk into the
        object adds several cm^3 at once, so 2 cm^3 separates the two.
    max_joint_violation_rad = 0.1: the optimiser's hinge allows small overshoot; 0.1 rad
        (6 degrees) in total over all joints is within the spread of measured ranges.
    max_self_pen_m = 0.005: finger capsules are approximate (radius 0.8 x median); a few mm of
        overlap is fingers touching side by side, more is fingers passing through each other.
    min_epsilon = 0.001: the force-closure threshold of the project's outside evaluation
        (notes/holding.md); epsilon is the largest unit-grip disturbance resisted in every
        wrench direction, 0 for a hand on one side of the object (it cannot pull), so
        anything above numerical noise means the contacts oppose each other. It is cheap
        (5-30 ms) and rejects one-sided grasps before the grip test is run.
    min_grip_directions = 6: a grasp that holds must hold whichever way gravity pulls:
        the grip test squeezes the fingers (0.15 rad, 0.3 N m a joint, a light grip), so
        unlike a static rigid hand it can resist gravity pulling the object out through
        the hand's opening; DexGraspNet, BODex and UniDexGrasp require all six directions
        with such a squeeze. The grip test's own constants and their reasons are in
        `physics.grip` (effective friction 0.8: skin on household materials).
    max_grip_cm = 1.5: a margin under the 2 cm at which a direction counts as dropped. The
        simulated grip is chaotic: moving the hand's vertices by 3e-8 m (float32 rounding)
        moved one stored grasp's largest displacement from 1.88 cm to anywhere in 1.46-2.48
        cm, while most grasps moved by under 0.05 cm. A grasp that only just holds in this
        simulator would drop in another (an outside evaluator's, or a real hand), so
        acceptance asks for 0.5 cm to spare; it costs 9.5 % of the grasps held in all six
        (14 021 v3 grasps, 1332 with 1.5-2 cm).
    """

    contact_m: float = CONTACT_M
    min_fingers: int = 2
    max_joint_violation_rad: float = 0.1
    max_self_pen_m: float = 0.005
    max_depth_cm: float = 0.5
    max_volume_cm3: float = 2.0
    min_epsilon: float = 0.001
    min_grip_directions: int = 6
    max_grip_cm: float = 1.5


@dataclass(frozen=True)
class GraspQuality:
    """Measured values of one grasp (NaN when the filter was not reached) and the verdict.

    thumb_sd_mm: the closest thumb-pulp vertex's signed distance (mm, negative inside);
    thumb_region: 1 when strict region contact holds; cr: the paper's condition ratio;
    fingers: number of other fingers in contact; joint_violation_rad; self_pen_mm;
    depth_cm; volume_cm3; epsilon: Ferrari-Canny epsilon (mu 0.5); contacts: how many
    hand contacts it was computed from; grip_held: gravity directions (of six) the grip test
    held the object along; grip_max_cm: the largest object displacement over the directions
    run (a direction stops once the object has moved 2 cm; the test stops at the first
    direction that drops, so for a grasp rejected by it both count only the directions run);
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
    epsilon: float = math.nan
    contacts: float = math.nan
    grip_held: float = math.nan
    grip_max_cm: float = math.nan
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
    transforms: np.ndarray,
    joint_violation_rad: float,
    self_pen_m: float,
    scene,
    region_point_ids: np.ndarray,
    vertex_sets: dict,
    sealed_faces: np.ndarray,
    holding,
    config: FilterConfig = FilterConfig(),
    simulate: bool = True,
) -> GraspQuality:
    """Run the filters on one posed hand.

    vertices (V, 3) metres, object frame; transforms (16, 4, 4) the joints' world transforms
    (for the grip test's articulated hand); joint_violation_rad, self_pen_m: from the hand
    module's measures at this pose; scene: `fitting.scene.Scene`; region_point_ids (P,) into
    scene.sample_points; vertex_sets: the asset's sets; sealed_faces (F', 3); holding: the
    object's `synth.holding.ObjectHolding`; simulate False skips the grip test (its values
    stay NaN and it counts as passed: for tests and quick looks, never for a dataset -
    `regiongrasp synth` always simulates).
    """
    from regiongrasp_cli import metrics
    q: dict = {}
    sd = scene.distance.signed_distance(vertices)  # (V,)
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
    eps, ncon = holding.epsilon(vertices)
    q["epsilon"], q["contacts"] = eps, float(ncon)
    if not eps > config.min_epsilon:
        return GraspQuality(**q, failed="closure")
    if not simulate:
        return GraspQuality(**q)
    g = holding.grip(vertices, transforms, stop_on_drop=True)
    q["grip_held"] = float(sum(g.held.values()))
    q["grip_max_cm"] = float(max(g.displacement_cm.values()))
    if q["grip_held"] < config.min_grip_directions or not q["grip_max_cm"] < config.max_grip_cm:
        return GraspQuality(**q, failed="grip")
    return GraspQuality(**q)
