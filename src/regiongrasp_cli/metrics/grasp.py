"""The full per-grasp metric set, from one grasp's hand mesh and one object.

`evaluate_grasp` computes the hand vertices' signed distance to the object once and derives
every contact metric from it, then IV on the 1 mm grid and, when asked, the simulations and
the holding measures (`metrics.holding`).
Per-part wall times (seconds) come back in `timings` for the benchmark.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np

from regiongrasp_cli.metrics.contact import (
    condition_ratio,
    contact_area,
    finger_contact,
    region_contact,
    vertex_areas,
)
from regiongrasp_cli.metrics.geometry import ObjectGeometry
from regiongrasp_cli.metrics.holding import GripSetup, HoldingObject, closure_values, grip_values
from regiongrasp_cli.metrics.penetration import interpenetration_volume, penetration_depth
from regiongrasp_cli.tolerances import CONTACT_M

FINGERS = ("thumb", "index", "middle", "ring", "little")


@dataclass(frozen=True)
class GraspMetrics:
    """Every per-grasp value. Units in the names; None where not computed (e.g. no simulation).

    cr: fraction in [0, 1]; region_contact, in_contact: bools; finger_contact: finger ->
    bool (and "palm"); num_fingers_in_contact: 0-5; gd_cm: ObMan displacement; strict_*: the
    six-direction test; epsilon, force_closure: Ferrari-Canny; grip_*: the grip test
    (`metrics.holding`); joint_limit_violation: radians beyond the hand's limits (given by the
    hand layer, not computed here).
    """

    cr: float
    region_contact: bool | None
    in_contact: bool | None
    contact_area_cm2: float | None
    finger_contact: dict | None
    num_fingers_in_contact: int | None
    iv_cm3: float | None
    depth_cm: float | None
    gd_cm: float | None = None
    sim_failed: bool | None = None
    strict_gd_cm: float | None = None
    strict_stable: bool | None = None
    epsilon: float | None = None
    force_closure: bool | None = None
    grip_held: int | None = None
    grip_success: bool | None = None
    grip_max_cm: float | None = None
    joint_limit_violation: float | None = None
    timings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


def finger_groups(vertex_sets: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The finger_* groups (and palm) of a hand's vertex sets, keyed by short name."""
    groups = {f: vertex_sets[f"finger_{f}"] for f in FINGERS if f"finger_{f}" in vertex_sets}
    if "palm" in vertex_sets:
        groups["palm"] = vertex_sets["palm"]
    return groups


def object_signed_distances(vertices: np.ndarray, obj: ObjectGeometry) -> np.ndarray:
    """Signed distances of many grasps' vertices to one object in one query.

    vertices : (B, V, 3) metres -> (B, V). libigl answers each point on its own, so these are
    the values `evaluate_grasp` gets grasp by grasp (tested), without rebuilding the object's
    AABB tree and winding-number hierarchy for every grasp.
    """
    v = np.asarray(vertices, dtype=np.float64)
    return obj.signed_distance(v.reshape(-1, 3)).reshape(v.shape[:2])


def evaluate_grasp(
    vertices: np.ndarray,
    faces: np.ndarray,
    sealed_faces: np.ndarray,
    vertex_sets: dict[str, np.ndarray],
    obj: ObjectGeometry | None,
    *,
    tree=None,
    region_mask: np.ndarray | None = None,
    areas: np.ndarray | None = None,
    simulator=None,
    parts: Sequence | None = None,
    object_key: str = "object",
    strict: bool = False,
    joint_limit_violation: float | None = None,
    threshold: float = CONTACT_M,
    occupancy_cache: str | None = None,
    object_sd: np.ndarray | None = None,
    contact: bool = True,
    iv: bool = True,
    holding: HoldingObject | None = None,
    grip: GripSetup | None = None,
    joint_transforms: np.ndarray | None = None,
) -> GraspMetrics:
    """All metrics of one grasp.

    vertices : (V, 3) metres; faces : (F, 3) the open hand surface; sealed_faces : (F', 3)
    watertight; vertex_sets must hold "thumb_pulp" and may hold finger_* and palm; obj: the
    object (mesh, cloud, region). With `obj` None only CR is computed (from `tree` and
    `region_mask` over a point cloud). `simulator` (a physics.Simulator) and `parts` (convex
    parts) enable GD; `strict` adds the six-direction test. `areas` : (V,) vertex areas in m^2
    when the caller caches them for a fixed topology (vertex areas do change with the pose, so
    pass them only for the same vertices). `occupancy_cache`: npz path for the object's IV
    occupancy grid (see ObjectGeometry.occupancy). `object_sd` : (V,) the vertices' signed
    distances to `obj` when the caller has them (`object_signed_distances` answers many
    grasps in one libigl call: the same values, the object's trees built once). The quick
    report of `generate` (metrics.options.TIERS) leaves parts out, as None, every other value the
    same as without them: `contact` False queries the thumb-pulp vertices alone (`object_sd`
    then (P,), theirs), enough for region contact, and leaves out in_contact, contact area,
    finger contact and depth, which need every vertex; `iv` False leaves out IV. `holding`
    (`metrics.holding.holding_object`) adds epsilon and force closure; `grip` with
    `joint_transforms` (16, 4, 4), the hand's posed joints, adds the grip test.
    """
    t = {}
    t0 = time.perf_counter()
    verts = np.asarray(vertices, dtype=np.float64)
    pulp_ids = np.asarray(vertex_sets["thumb_pulp"], dtype=np.int64)
    if obj is not None:
        tree, region_mask = obj.tree, obj.region_mask()
    cr = condition_ratio(verts[pulp_ids], tree, region_mask)
    t["cr"] = time.perf_counter() - t0
    if obj is None:
        return GraspMetrics(cr, None, None, None, None, None, None, None,
                            joint_limit_violation=joint_limit_violation, timings=t)

    t0 = time.perf_counter()
    if contact:
        sd = obj.signed_distance(verts) if object_sd is None else np.asarray(object_sd)
        if areas is None:
            areas = vertex_areas(verts, faces)
        groups = finger_groups(vertex_sets)
        fingers = finger_contact(sd, groups, threshold)
        metrics = dict(
            region_contact=region_contact(verts[pulp_ids], sd[pulp_ids], tree, region_mask, threshold),
            in_contact=bool((sd <= threshold).any()),
            contact_area_cm2=contact_area(sd, areas, threshold),
            finger_contact=fingers,
            num_fingers_in_contact=int(sum(fingers.get(f, False) for f in FINGERS)),
            depth_cm=penetration_depth(sd),
        )
    else:  # the thumb pulp's signed distances alone: region contact, nothing else of the hand
        pulp_sd = (obj.signed_distance(verts[pulp_ids]) if object_sd is None
                   else np.asarray(object_sd))
        metrics = dict(region_contact=region_contact(verts[pulp_ids], pulp_sd, tree, region_mask, threshold),
                       in_contact=None, contact_area_cm2=None, finger_contact=None, num_fingers_in_contact=None,
                       depth_cm=None)
    t["contact"] = time.perf_counter() - t0

    metrics["iv_cm3"] = None
    if iv:
        t0 = time.perf_counter()
        metrics["iv_cm3"] = interpenetration_volume(verts, sealed_faces, obj.vertices, obj.faces,
                                                    occupancy=obj.occupancy(cache_file=occupancy_cache))
        t["iv"] = time.perf_counter() - t0

    if simulator is not None and parts is not None:
        t0 = time.perf_counter()
        sim = simulator.displacement(verts, faces, object_key, parts)
        metrics.update(gd_cm=sim.displacement_cm, sim_failed=sim.failed)
        t["sim"] = time.perf_counter() - t0
        if strict:
            t0 = time.perf_counter()
            res = simulator.strict_displacement(verts, faces, object_key, parts)
            metrics.update(strict_gd_cm=res.max_displacement_cm, strict_stable=res.stable)
            t["strict_sim"] = time.perf_counter() - t0
    if holding is not None:
        t0 = time.perf_counter()
        metrics.update(closure_values(verts, holding))
        t["closure"] = time.perf_counter() - t0
        if grip is not None and joint_transforms is not None:
            t0 = time.perf_counter()
            metrics.update(grip_values(verts, joint_transforms, grip, object_key, holding))
            t["grip"] = time.perf_counter() - t0
    return GraspMetrics(cr=cr, joint_limit_violation=joint_limit_violation, timings=t, **metrics)
