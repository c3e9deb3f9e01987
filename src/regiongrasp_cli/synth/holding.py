"""Does a synthesised grasp hold: force closure and the grip test on one object, prepared once
per object (`ObjectHolding.build`) and shared by the acceptance filters (`synth.filters`)
and the re-checks of stored grasps (tests, tests/benchmarks/bench_holding.py --dataset).

The measures themselves live in `physics.closure` (Ferrari-Canny epsilon) and
`physics.grip` (articulated squeezing hand, gravity along six directions); this module only
binds them to one object and one hand model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(eq=False)
class ObjectHolding:
    """key: the object's id (the grip tester's shape cache key); mesh: trimesh (metres, the
    object frame); frame: (centre of mass, largest radius) for the torques; shape: the convex
    parts as a `physics.simulate.ObjectShape`; volume m^3; sdf: the SDF grid (speeds up the
    contact search); weights (V, 16), joint_axes (15, 3, 3), parents (16,) of the hand model;
    tester: a `physics.grip.GripTester` (None until the first grip test)."""

    key: str
    mesh: object
    frame: tuple
    shape: object
    volume: float
    sdf: object
    weights: np.ndarray
    joint_axes: np.ndarray
    parents: tuple
    settings: object = None
    tester: object = None

    @classmethod
    def build(cls, key: str, mesh, parts, hand_model, sdf=None, settings=None) -> "ObjectHolding":
        """mesh: the closed object mesh; parts: its convex parts (trimesh); hand_model: a
        `hand.HandModel`; settings: `physics.grip.GripSettings` (None: its defaults)."""
        from regiongrasp_cli.physics.closure import object_frame
        from regiongrasp_cli.physics.grip import GripSettings
        from regiongrasp_cli.physics.simulate import ObjectShape

        return cls(key, mesh, object_frame(mesh), ObjectShape.from_parts(list(parts)), float(abs(mesh.volume)), sdf,
                   np.asarray(hand_model.weights), np.asarray(hand_model.joint_axes),
                   tuple(int(p) for p in hand_model.parents), settings or GripSettings())

    def epsilon(self, vertices: np.ndarray) -> tuple[float, int]:
        """Ferrari-Canny epsilon of a posed hand (V, 3) and its number of contacts."""
        from regiongrasp_cli.physics.closure import contact_wrenches, find_contacts, wrench_epsilon

        con = find_contacts(vertices, self.mesh, sdf=self.sdf)
        if len(con.points) == 0:
            return 0.0, 0
        return float(wrench_epsilon(contact_wrenches(con.points, con.normals, *self.frame))), len(con.points)

    def grip(self, vertices: np.ndarray, transforms: np.ndarray, stop_on_drop: bool = False):
        """The grip test (`physics.grip.GripResult`) of a posed hand: vertices (V, 3),
        transforms (16, 4, 4) its joints' world transforms."""
        from regiongrasp_cli.physics.grip import GripTester, hand_rig

        if self.tester is None:
            self.tester = GripTester(self.settings)
        rig = hand_rig(vertices, self.weights, transforms, self.joint_axes, self.parents, self.settings.squeeze_rad)
        return self.tester.test(rig, self.key, self.shape, self.volume, stop_on_drop=stop_on_drop)

    def close(self) -> None:
        if self.tester is not None:
            self.tester.close()
            self.tester = None


HAND_COLUMNS = ("global_orient", "hand_pose", "betas", "transl")


def stored_hand(hand_model, arrays: dict, row: int) -> tuple[np.ndarray, np.ndarray]:
    """The posed hand of one stored grasp as every holding check sees it: vertices (V, 3)
    and joint transforms (16, 4, 4), float64, from row `row` of the float32 dataset columns
    (global_orient, hand_pose, betas, transl), the hand evaluated alone. Acceptance and
    re-check both go through here because the grip test is chaotic: evaluating the hand in a
    batch of another size changes its float32 vertices by up to 3e-8 m, and that alone moved
    one stored grasp's largest displacement from 1.81 to 2.03 cm (held -> dropped)."""
    import torch

    with torch.no_grad():
        out = hand_model(*(torch.as_tensor(np.asarray(arrays[k][row:row + 1], dtype=np.float32))
                           for k in HAND_COLUMNS))
    return out.vertices.numpy()[0].astype(np.float64), out.transforms.numpy()[0].astype(np.float64)


def recheck(holding: ObjectHolding, hand_model, arrays: dict, rows) -> list[tuple[float, int, float]]:
    """Re-measure stored grasps from their parameters: arrays, dataset columns (global_orient,
    hand_pose, betas, transl); rows: indices -> per row (epsilon, directions held of six,
    largest displacement cm), all six directions run, each hand posed by `stored_hand`."""
    res = []
    for r in rows:
        v, t = stored_hand(hand_model, arrays, int(r))
        eps, _ = holding.epsilon(v)
        g = holding.grip(v, t)
        res.append((eps, int(sum(g.held.values())), float(max(g.displacement_cm.values()))))
    return res
