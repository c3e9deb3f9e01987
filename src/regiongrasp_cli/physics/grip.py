"""Grip test in pybullet: an articulated hand squeezes the object; gravity from six directions.

The hand (`Rig`) is a multibody: a fixed base (the palm and wrist) and one link per finger
joint, each link one convex collision part (the convex hull of the posed hand vertices whose
largest skinning weight is that joint's; `hand_rig`), jointed to its parent by a hinge about
the joint's flexion axis through the joint's posed position. Angle 0 is the grasp pose; each
hinge has a position motor with target `squeeze_rad` (flexion towards a fist) and at most
`torque_limit` N m, so the fingers close onto the object and press it. The hinges only
flex: abduction and twist stay as posed (rigid).

The object is a dynamic compound of its convex parts (`simulate.ObjectShape`, the V-HACD
parts of the objects cache) with mass volume x `density`.

Procedure (`GripTester.test`), from a fresh world every grasp (so the result depends on
nothing but the inputs): `settle_steps` with gravity off while the fingers close; the state
is saved; for each of +x, -x, +y, -y, +z, -z, from that saved state, gravity (9.81 m/s^2)
along it for `test_steps`, stopping early once the object has moved `hold_cm`. Held in a
direction when the object's centre of mass moved less than `hold_cm` (2 cm) from its settled
position; grip success when held in all six.

Constants (`GripSettings` defaults) and why:
- time step 1/240 s (pybullet's default and the ObMan recipe), 50 solver iterations;
- settle 0.1 s (24 steps): the motors close 0.15 rad in about 10 steps here;
- 0.5 s (120 steps) per direction, half the usual 1 s for time: an unheld object falls
  2 cm in 0.064 s (16 steps) in free fall; only a slow creep (under 4 cm/s) can pass 2 cm
  between 0.5 and 1 s: on 48 synth-val-v0 grasps 1 s (240 steps) gave the same grip
  verdict for every grasp (8 held), though held directions fell from 2.15 to 1.83 a grasp;
- squeeze 0.15 rad (8.6 degrees) per joint, torque limit 0.3 N m per joint (a light grip:
  about 6 N at a fingertip 5 cm from the knuckle, a small fraction of a maximal
  voluntary finger flexion);
- friction: Bullet multiplies the two bodies' coefficients, so the hand is set to 0.8 and
  the object to 1.0: effective 0.8, skin on household materials (dry skin against
  metal, glass, plastic, wood is typically 0.4-1.0: Derler & Gerhardt 2012, "Tribology of
  skin: review and analysis of experimental results for the friction coefficient of human
  skin", Tribology Letters 45:1-27); no spinning or rolling friction;
- object density 500 kg/m^3 (between wood and water: household objects with hollow or light
  parts); hand links 1000 kg/m^3 (soft tissue), world gravity acts on them too.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from regiongrasp_cli.physics.simulate import GRAVITY_DIRECTIONS, ObjectShape, write_parts_obj, import_pybullet


@dataclass(frozen=True)
class GripSettings:
    time_step: float = 1.0 / 240.0
    solver_iterations: int = 50
    settle_steps: int = 24
    test_steps: int = 120
    gravity: float = 9.81
    squeeze_rad: float = 0.15
    torque_limit: float = 0.3
    hand_friction: float = 0.8
    object_friction: float = 1.0
    density: float = 500.0
    hand_density: float = 1000.0
    hold_cm: float = 2.0

    @property
    def effective_friction(self) -> float:
        """The coefficient Bullet uses between hand and object (the product, clamped at 10)."""
        return min(self.hand_friction * self.object_friction, 10.0)


@dataclass(frozen=True)
class GripResult:
    """Per-direction displacement of the object (cm, from its settled position; a direction
    stopped early reports the value where it stopped, >= hold_cm), which were held, whether
    all six were (`success`), and how far the object moved while the fingers settled."""

    displacement_cm: dict
    held: dict
    success: bool
    settle_cm: float


@dataclass(frozen=True, eq=False)
class Rig:
    """An articulated gripper at its grasp pose, in the object frame (metres).

    parts: per link, the points (n, 3) whose convex hull is its collision shape (link 0 the
    fixed base; a link with fewer than 4 points has none); parents (L,): parent link, -1 for
    the base, parents[i] < i; pivots (L, 3): hinge points (pivots[0]: the base's origin);
    axes (L, 3): unit hinge axes (row 0 unused); closing (L,): the motor targets, radians
    from the grasp pose (row 0 unused).
    """

    parts: tuple
    parents: tuple
    pivots: np.ndarray
    axes: np.ndarray
    closing: np.ndarray


def hand_rig(vertices: np.ndarray, weights: np.ndarray, transforms: np.ndarray, joint_axes: np.ndarray,
             parents, squeeze_rad: float = GripSettings.squeeze_rad) -> Rig:
    """The rig of one posed hand.

    vertices (V, 3) posed; weights (V, 16) skinning weights; transforms (16, 4, 4) the joints'
    world transforms (`HandOutput.transforms`); joint_axes (15, 3, 3) the asset's (flexion,
    abduction, twist) axes in the template frame; parents (16,). A hinge's world axis is its
    parent's accumulated rotation applied to the joint's flexion axis (exact for a joint
    posed by flexion alone, to first order otherwise); every joint closes by squeeze_rad.
    """
    from regiongrasp_cli.hand.derive import dominant_joint

    v = np.asarray(vertices, dtype=np.float64)
    seg = dominant_joint(np.asarray(weights))
    t = np.asarray(transforms, dtype=np.float64)
    n = t.shape[0]
    axes = np.zeros((n, 3))
    for j in range(1, n):
        a = t[parents[j], :3, :3] @ np.asarray(joint_axes[j - 1, 0], dtype=np.float64)
        axes[j] = a / np.linalg.norm(a)
    closing = np.full(n, float(squeeze_rad))
    closing[0] = 0.0
    return Rig(tuple(v[seg == j] for j in range(n)), tuple(int(p) for p in parents), t[:, :3, 3].copy(), axes, closing)


def _hull_points(points: np.ndarray, max_vertices: int = 48) -> np.ndarray | None:
    """The convex hull's vertices of (n, 3), at most max_vertices (farthest point subset);
    None for fewer than 4 points or a flat set."""
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 4:
        return None
    try:
        hv = points[ConvexHull(points).vertices]
    except QhullError:
        return None
    if len(hv) > max_vertices:
        keep = [0]
        d = np.linalg.norm(hv - hv[0], axis=1)
        for _ in range(max_vertices - 1):
            keep.append(int(d.argmax()))
            d = np.minimum(d, np.linalg.norm(hv - hv[keep[-1]], axis=1))
        hv = hv[sorted(keep)]
    return hv


class GripTester:
    """One pybullet DIRECT client; each `test` starts from an empty world."""

    def __init__(self, settings: GripSettings = GripSettings()) -> None:
        self.p = import_pybullet()
        self.settings = settings
        self.client = self.p.connect(self.p.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="regiongrasp-grip-")
        self._files: dict[str, str] = {}

    def close(self) -> None:
        if self.client is not None and self.p.isConnected(self.client):
            self.p.disconnect(self.client)
        self.client = None
        self._tmp.cleanup()

    def _reset(self) -> None:
        p, c, s = self.p, self.client, self.settings
        p.resetSimulation(physicsClientId=c)
        p.setTimeStep(s.time_step, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=s.solver_iterations, deterministicOverlappingPairs=1,
                                    physicsClientId=c)
        p.setGravity(0, 0, 0, physicsClientId=c)

    def _object(self, key: str, shape: ObjectShape, mass: float) -> int:
        p, c = self.p, self.client
        if key not in self._files:
            path = os.path.join(self._tmp.name, f"object-{len(self._files)}.obj")
            write_parts_obj(shape.hulls, path)
            self._files[key] = path
        sid = p.createCollisionShape(p.GEOM_MESH, fileName=self._files[key], physicsClientId=c)
        if sid < 0:
            raise RuntimeError("pybullet could not build the object's collision shape")
        body = p.createMultiBody(baseMass=float(mass), baseCollisionShapeIndex=sid,
                                 basePosition=np.asarray(shape.com, dtype=np.float64).tolist(), physicsClientId=c)
        p.changeDynamics(body, -1, lateralFriction=self.settings.object_friction, restitution=0.0,
                         physicsClientId=c)
        return body

    def _rig(self, rig: Rig) -> tuple[int, list[int]]:
        from scipy.spatial import ConvexHull

        p, c, s = self.p, self.client, self.settings
        shapes, masses, centres = [], [], []
        for pts, pivot in zip(rig.parts, rig.pivots):
            hv = _hull_points(np.asarray(pts, dtype=np.float64))
            if hv is None:
                shapes.append(-1)
                masses.append(0.001)
                centres.append([0.0, 0.0, 0.0])
                continue
            local = hv - pivot
            shapes.append(p.createCollisionShape(p.GEOM_MESH, vertices=local.tolist(), physicsClientId=c))
            masses.append(max(ConvexHull(local).volume * s.hand_density, 0.001))
            centres.append(local.mean(0).tolist())
        links = range(1, len(rig.parts))
        body = p.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=shapes[0], basePosition=rig.pivots[0].tolist(),
            linkMasses=[masses[i] for i in links],
            linkCollisionShapeIndices=[shapes[i] for i in links],
            linkVisualShapeIndices=[-1 for _ in links],
            linkPositions=[(rig.pivots[i] - rig.pivots[rig.parents[i]]).tolist() for i in links],
            linkOrientations=[[0, 0, 0, 1] for _ in links],
            linkInertialFramePositions=[centres[i] for i in links],
            linkInertialFrameOrientations=[[0, 0, 0, 1] for _ in links],
            linkParentIndices=[rig.parents[i] for i in links],
            linkJointTypes=[p.JOINT_REVOLUTE for _ in links],
            linkJointAxis=[rig.axes[i].tolist() for i in links],
            physicsClientId=c,
        )
        joints = list(range(len(rig.parts) - 1))
        for link in [-1] + joints:
            p.changeDynamics(body, link, lateralFriction=s.hand_friction, restitution=0.0, physicsClientId=c)
        p.setJointMotorControlArray(body, joints, p.POSITION_CONTROL,
                                    targetPositions=[float(rig.closing[i]) for i in links],
                                    forces=[s.torque_limit] * len(joints), physicsClientId=c)
        return body, joints

    def _position(self, body: int) -> np.ndarray:
        return np.asarray(self.p.getBasePositionAndOrientation(body, physicsClientId=self.client)[0])

    def test(self, rig: Rig, object_key: str, shape: ObjectShape, volume: float, stop_on_drop: bool = False) -> GripResult:
        """Grip test of one grasp: the rig (object frame), the object's convex parts as an
        ObjectShape cached under object_key, its volume in m^3 (mass = volume x density).
        stop_on_drop: stop at the first direction that lets the object go (the verdict is
        then known: not held in all six); the result lists only the directions run."""
        p, c, s = self.p, self.client, self.settings
        self._reset()
        obj = self._object(object_key, shape, volume * s.density)
        self._rig(rig)
        start = np.asarray(shape.com, dtype=np.float64)
        for _ in range(s.settle_steps):
            p.stepSimulation(physicsClientId=c)
            # quasi-static settling: overlap pushes the object out, never throws it
            p.resetBaseVelocity(obj, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        settled = self._position(obj)
        state = p.saveState(physicsClientId=c)
        moved = {}
        for name, direction in GRAVITY_DIRECTIONS.items():
            p.restoreState(stateId=state, physicsClientId=c)
            p.setGravity(*(np.asarray(direction) * s.gravity).tolist(), physicsClientId=c)
            d = 0.0
            for i in range(s.test_steps):
                p.stepSimulation(physicsClientId=c)
                if (i + 1) % 8 == 0 or i + 1 == s.test_steps:
                    d = float(np.linalg.norm(self._position(obj) - settled) * 100.0)
                    if not np.isfinite(d) or d >= s.hold_cm:
                        break
            moved[name] = d if np.isfinite(d) else float("inf")
            if stop_on_drop and not moved[name] < s.hold_cm:
                break
        p.removeState(state, physicsClientId=c)
        held = {k: v < s.hold_cm for k, v in moved.items()}
        return GripResult(moved, held, len(held) == len(GRAVITY_DIRECTIONS) and all(held.values()), float(np.linalg.norm(settled - start) * 100.0))
