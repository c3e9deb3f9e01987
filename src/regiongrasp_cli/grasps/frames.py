"""The poses the screen's further rounds of draws show the network the object in.

The network's samples depend on how a mesh is posed: on the benchmark's test objects turned
by a random rotation, fewer of the bundled weights' draws pass the screen than upright (394
against 623 of 3200 draws on the first 4 test objects, 5 regions each, 160 draws a region).
Shown the same turned clouds with their longest principal axis along +z or -z, they pass as
often as upright (614; on the next 8 test objects 1202 and 1335 against 1067 as given and
1203 upright: `docs/screen-and-refine.md`). So when the first round, drawn on the object
as given, leaves the screen short, the further rounds (`grasps.generate`) turn the cloud:

    round 1: longest axis up; round 2: longest axis down; round 3: as given; then again.

The turn is a function of the cloud's shape alone (principal axes of the points about their
mean, signs fixed by the skew of the points along each axis), so a turned copy of a mesh gets
the same principal frame. Shapes: N points.
"""

from __future__ import annotations

import numpy as np

SCHEDULE = ("long-up", "long-down", "given")


def principal_frame(points: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the cloud's shortest, middle and longest principal axes, each signed so the
    points' third moment along it is not negative, then the middle one set to make the frame
    right-handed. points (N, 3), any frame."""
    c = np.asarray(points, dtype=np.float64)
    c = c - c.mean(0)
    _, axes = np.linalg.eigh(c.T @ c)  # columns, ascending variance
    axes = axes.T.copy()
    for k in (0, 2):
        if ((c @ axes[k]) ** 3).mean() < 0:
            axes[k] = -axes[k]
    axes[1] = np.cross(axes[2], axes[0])
    return axes


def redraw_turn(points: np.ndarray, round_: int) -> np.ndarray | None:
    """The rotation (3, 3) about the cloud's origin that further round `round_` (>= 1) of the
    screen's draws sees the cloud (N, 3) turned by, or None: as given."""
    name = SCHEDULE[(round_ - 1) % len(SCHEDULE)]
    if name == "given":
        return None
    short, middle, long_ = principal_frame(points)
    if name == "long-up":  # x: the shortest axis, z: the longest
        return np.stack([short, middle, long_])
    return np.stack([short, -middle, -long_])  # long-down: turned half a revolution about x
