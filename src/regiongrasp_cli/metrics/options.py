"""What the metrics compute: `MetricsOptions`, the quick and full tiers, and the values a
set of options leaves out."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.physics.grip import GripSettings
from regiongrasp_cli.physics.simulate import SimSettings


@dataclass(frozen=True)
class MetricsOptions:
    """What to compute. `cloud_only` allows point-cloud objects (CR and diversity only); `iv`
    False leaves out IV (and with it CCA/IV), `simulate` False the displacement test: the
    other values are computed by the same code either way (`tier_options` names the two tiers).
    `contact` False measures the thumb pulp's signed distances only (region contact) and leaves
    out in_contact, contact area, finger contact and depth, which need every hand vertex's.
    `closure` False leaves out epsilon and force closure, `grip` False the grip test (the slow
    part: about 0.15 s a grasp, 0.3 s for one that holds; `metrics.holding`)."""

    simulate: bool = True
    strict: bool = False
    sim: SimSettings = field(default_factory=SimSettings)
    seed: int = 0
    kmeans_k: int = 20
    cloud_only: bool = False
    convex_hull_only: bool = False
    contact: bool = True
    iv: bool = True
    closure: bool = True
    grip: bool = True
    grip_settings: GripSettings = field(default_factory=GripSettings)

    @property
    def tier(self) -> str:
        """"full" (every value), "quick" (`tier_options("quick")`) or "partial" (other subsets)."""
        parts = (self.contact, self.iv, self.simulate, self.closure, self.grip)
        return "full" if all(parts) else "quick" if not any(parts) else "partial"


TIERS = ("quick", "full")
"""The metric sets of `generate --metrics` (metrics/README.md, "Quick and full reports").
quick (generate's default): CR and strict region contact (the thumb pulp's nearest cloud points
and its ~50 vertices' signed distances), joint limits, DivDist and the cluster entropy, about
0.1 s for 20 grasps on the mug. full (`--metrics full`, `regiongrasp metrics OUTDIR`): also
in contact, contact area, finger contact and depth (every hand vertex's signed distance,
0.2-0.4 s for 20 grasps), IV with CCA/IV (0.3 s) and the pybullet displacement test (GD,
sim_failed, gd_stable; 35 steps with the hand a static concave mesh, about 1.8 s), the
Ferrari-Canny epsilon and force closure (about 35 ms a grasp) and the grip test (grip_held,
grip_success, grip_max_cm; about 0.15 s a grasp, 0.3 s for one that holds)."""


def tier_options(tier: str, *, simulate: bool = True, grip: bool = True, seed: int = 0) -> MetricsOptions:
    """MetricsOptions of a tier: "quick" (CR, region contact, joint limits, diversity) or
    "full" (everything; the simulation unless `simulate` is False, the grip test unless
    `grip` is False)."""
    if tier not in TIERS:
        raise InputError(f"metrics tier must be one of {', '.join(TIERS)}, got {tier!r}")
    if tier == "quick":
        return MetricsOptions(simulate=False, contact=False, iv=False, closure=False, grip=False, seed=seed)
    return MetricsOptions(simulate=simulate, grip=grip, seed=seed)


LEFT_OUT = {  # option -> the report's values it adds
    "contact": ("in_contact", "contact_area_cm2", "finger_contact", "num_fingers_in_contact", "depth_cm"),
    "iv": ("iv_cm3", "cca_iv"),
    "simulate": ("gd_cm", "sim_failed", "gd_stable"),
    "closure": ("epsilon", "force_closure"),
    "grip": ("grip_held", "grip_success", "grip_max_cm"),
}


def left_out(options: MetricsOptions) -> list[str]:
    """The report values that `options` leaves out (empty for the full set; `strict` and
    ground truth are extras, not counted)."""
    if options.cloud_only:
        return []  # a point cloud has no surface metrics at all (the report's note says so)
    return [key for flag, keys in LEFT_OUT.items() if not getattr(options, flag) for key in keys]


def default_workers() -> int:
    return max(1, min(4, (os.cpu_count() or 1)))
