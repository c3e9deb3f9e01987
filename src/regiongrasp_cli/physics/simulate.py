"""Grasp displacement (GD) in pybullet, the ObMan recipe, and a stricter six-direction variant.

The hand is a static concave triangle mesh (mass 0), the object a rigid compound of convex
parts (mass 1 kg) starting at rest where the grasp puts it; gravity pulls it and the hand
holds it, or not. GD = distance moved by the object's centre of mass, in cm.

ObMan recipe (`SimSettings()` defaults): pybullet DIRECT, time step 1/240 s, 35 steps
(0.146 s), 150 solver iterations, gravity 9.8 m/s^2 along one axis (-z here by default; the
object frame has no canonical "down", so the axis is a setting), hand friction 3 and
restitution 0, object friction 3 and restitution 0.5, pybullet's default damping. A
simulation that fails (pybullet error, non-finite state) counts as `fail_displacement_cm`
(10 cm). Unheld, the object falls g dt^2 n (n + 1) / 2 = 10.72 cm in 35 steps
(semi-implicit Euler), a little less with pybullet's default linear damping.

Strict variant (`strict_displacement`): the same set-up with gravity along each of +-x, +-y,
+-z in turn (object reset between directions), 400 steps (1.67 s) each; reported: the largest
displacement over the six directions, and `stable` when it is under `stable_cm` (3 cm). A
direction stops early once the object has moved `strict_stop_cm` (10 cm): it has fallen.

One pybullet client per process (`get_simulator()`); objects' convex parts are turned into a
collision shape once and cached by a caller-given key.

Memory: pybullet 3.2.7 keeps a reference to every vertex it is handed (measured: about 0.2 kB
per hand vertex per grasp never comes back) and caches meshes loaded from files by name, so
neither in-memory nor file meshes are free of growth. The index list of a hand topology is
built once and reused (no growth from it); the world is reset every `reset_every` grasps
(bounds pybullet's own shape memory); the metrics command recycles its worker processes.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from typing import Sequence

import numpy as np

GRAVITY_DIRECTIONS = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


@dataclass(frozen=True)
class SimSettings:
    """Simulation constants; the defaults are the ObMan recipe."""

    time_step: float = 1.0 / 240.0
    steps: int = 35
    solver_iterations: int = 150
    gravity: float = 9.8
    gravity_axis: str = "-z"
    hand_friction: float = 3.0
    hand_restitution: float = 0.0
    object_mass: float = 1.0
    object_friction: float = 3.0
    object_restitution: float = 0.5
    fail_displacement_cm: float = 10.0
    strict_steps: int = 400
    strict_stop_cm: float = 10.0
    stable_cm: float = 3.0


@dataclass(frozen=True)
class SimResult:
    """One displacement test: `displacement_cm` (the fail value when `failed`)."""

    displacement_cm: float
    failed: bool


@dataclass(frozen=True)
class StrictSimResult:
    """Six-direction test: the largest displacement, per-direction values, and stability."""

    max_displacement_cm: float
    per_direction_cm: dict
    stable: bool
    failed: bool


def free_fall_distance(settings: SimSettings = SimSettings(), steps: int | None = None) -> float:
    """Distance in cm an unheld object falls in `steps` semi-implicit Euler steps (no damping)."""
    n = settings.steps if steps is None else steps
    return settings.gravity * settings.time_step**2 * n * (n + 1) / 2.0 * 100.0


def write_parts_obj(parts: Sequence[tuple[np.ndarray, np.ndarray]], path: str) -> None:
    """One OBJ with an `o` object per convex part; pybullet loads it as a compound of hulls."""
    lines = []
    offset = 1
    for i, (verts, faces) in enumerate(parts):
        lines.append(f"o part{i}")
        lines.extend(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in verts)
        lines.extend(f"f {a + offset} {b + offset} {c + offset}" for a, b, c in faces)
        offset += len(verts)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def parts_centre_of_mass(parts: Sequence) -> np.ndarray:
    """Volume-weighted centroid of convex parts (each a trimesh, convex hull taken): (3,)."""
    hulls = [part.convex_hull for part in parts]
    vols = np.array([max(h.volume, 0.0) for h in hulls])
    centres = np.array([h.center_mass if h.volume > 0 else h.vertices.mean(0) for h in hulls])
    if vols.sum() <= 0:
        return centres.mean(0)
    return (centres * vols[:, None]).sum(0) / vols.sum()


@dataclass(frozen=True, eq=False)
class ObjectShape:
    """An object's convex parts as the simulator builds them: the centre of mass (3,) and each
    part's convex hull as (vertices relative to it (n, 3), faces (m, 3)).

    `from_parts` computes it from trimesh parts (what `Simulator.object_shape` did inline);
    `to_arrays`/`from_arrays` keep it in an npz file, so that a later process simulates the
    same object without importing trimesh (~0.3 s).
    """

    com: np.ndarray
    hulls: tuple

    @classmethod
    def from_parts(cls, parts: Sequence) -> "ObjectShape":
        if not parts:
            raise ValueError("an object needs at least one convex part to simulate")
        com = parts_centre_of_mass(parts)
        hulls = [part.convex_hull for part in parts]
        return cls(com, tuple((np.asarray(h.vertices) - com, np.asarray(h.faces)) for h in hulls))

    def to_arrays(self) -> dict:
        return {"com": np.asarray(self.com, dtype=np.float64),
                "vertices": np.concatenate([v for v, _ in self.hulls]).astype(np.float64),
                "faces": np.concatenate([f for _, f in self.hulls]).astype(np.int64),
                "vertex_counts": np.array([len(v) for v, _ in self.hulls], dtype=np.int64),
                "face_counts": np.array([len(f) for _, f in self.hulls], dtype=np.int64)}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "ObjectShape":
        hulls, v0, f0 = [], 0, 0
        for nv, nf in zip(arrays["vertex_counts"].tolist(), arrays["face_counts"].tolist()):
            hulls.append((arrays["vertices"][v0:v0 + nv], arrays["faces"][f0:f0 + nf]))
            v0, f0 = v0 + nv, f0 + nf
        if not hulls or v0 != len(arrays["vertices"]) or f0 != len(arrays["faces"]):
            raise ValueError("object shape arrays do not add up")
        return cls(np.asarray(arrays["com"], dtype=np.float64).reshape(3), tuple(hulls))


def import_pybullet():
    """pybullet, imported without its build-time banner (printed by C code on stderr)."""
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real stderr (e.g. captured): import as is
        import pybullet

        return pybullet
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


class Simulator:
    """A pybullet DIRECT client, reused for every grasp of this process."""

    reset_every = 200
    """Grasps between world resets (each grasp leaves its hand collision shape behind)."""

    def __init__(self, settings: SimSettings = SimSettings()) -> None:
        self.p = import_pybullet()
        self.settings = settings
        self.client = self.p.connect(self.p.DIRECT)
        self._objects: dict[str, tuple[int, np.ndarray]] = {}
        self._files: dict[str, tuple[str, np.ndarray]] = {}
        self._since_reset = 0
        self._index_lists: dict = {}
        self._tmp = tempfile.TemporaryDirectory(prefix="regiongrasp-sim-")
        self._configure(settings)

    def _configure(self, settings: SimSettings) -> None:
        p, c = self.p, self.client
        p.setTimeStep(settings.time_step, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=settings.solver_iterations, physicsClientId=c)

    def close(self) -> None:
        if self.client is not None and self.p.isConnected(self.client):
            self.p.disconnect(self.client)
        self.client = None
        self._tmp.cleanup()

    def object_shape(self, key: str, parts: Sequence) -> tuple[int, np.ndarray]:
        """Collision shape id and centre of mass (3,) for an object's convex parts, cached by key.

        parts : sequence of trimesh.Trimesh convex parts in the object frame (metres), or
        their ObjectShape.
        """
        if key in self._objects:
            return self._objects[key]
        if key not in self._files:
            shape = parts if isinstance(parts, ObjectShape) else ObjectShape.from_parts(parts)
            path = os.path.join(self._tmp.name, f"object-{len(self._files)}.obj")
            write_parts_obj(shape.hulls, path)
            self._files[key] = (path, shape.com)
        path, com = self._files[key]
        sid = self.p.createCollisionShape(self.p.GEOM_MESH, fileName=path, physicsClientId=self.client)
        if sid < 0:
            raise RuntimeError("pybullet could not build the object's collision shape")
        self._objects[key] = (sid, com)
        return sid, com

    def _indices(self, faces: np.ndarray) -> list:
        """The flat index list for a hand topology, built once (pybullet leaks what it is given)."""
        f = np.ascontiguousarray(faces, dtype=np.int64)
        key = (f.shape, hash(f.tobytes()))
        if key not in self._index_lists:
            self._index_lists[key] = f.reshape(-1).tolist()
        return self._index_lists[key]

    def _maybe_reset(self) -> None:
        """pybullet will not free a removed body's concave mesh shape: start afresh now and then."""
        self._since_reset += 1
        if self._since_reset < self.reset_every:
            return
        self.p.resetSimulation(physicsClientId=self.client)
        self._configure(self.settings)
        self._objects.clear()  # shape ids are gone; the part files stay and are reloaded
        self._since_reset = 0

    def _add_bodies(self, hand_vertices, hand_faces, object_key, parts):
        p, c, s = self.p, self.client, self.settings
        if not np.isfinite(np.asarray(hand_vertices, dtype=np.float64)).all():
            raise FloatingPointError("hand vertices are not finite")
        self._maybe_reset()
        obj_shape, com = self.object_shape(object_key, parts)
        hand_shape = p.createCollisionShape(
            p.GEOM_MESH,
            vertices=np.asarray(hand_vertices, dtype=np.float64).tolist(),
            indices=self._indices(hand_faces),
            flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=c,
        )
        if hand_shape < 0:
            raise RuntimeError("pybullet could not build the hand's collision shape")
        hand = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=hand_shape, physicsClientId=c)
        obj = p.createMultiBody(
            baseMass=s.object_mass, baseCollisionShapeIndex=obj_shape, basePosition=com.tolist(), physicsClientId=c
        )
        p.changeDynamics(hand, -1, lateralFriction=s.hand_friction, restitution=s.hand_restitution, physicsClientId=c)
        p.changeDynamics(obj, -1, lateralFriction=s.object_friction, restitution=s.object_restitution, physicsClientId=c)
        return hand, hand_shape, obj, com

    def _remove(self, *bodies_and_shape) -> None:
        hand, _hand_shape, obj = bodies_and_shape
        p, c = self.p, self.client
        for body in (obj, hand):
            if body is not None and body >= 0:
                p.removeBody(body, physicsClientId=c)

    def _run(self, obj: int, com: np.ndarray, direction: Sequence[float], steps: int, stop_cm: float | None) -> float:
        p, c, s = self.p, self.client, self.settings
        p.resetBasePositionAndOrientation(obj, com.tolist(), [0, 0, 0, 1], physicsClientId=c)
        p.resetBaseVelocity(obj, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        g = np.asarray(direction, dtype=np.float64) * s.gravity
        p.setGravity(*g.tolist(), physicsClientId=c)
        check_every = 10
        for i in range(steps):
            p.stepSimulation(physicsClientId=c)
            if stop_cm is not None and (i + 1) % check_every == 0:
                pos = np.asarray(p.getBasePositionAndOrientation(obj, physicsClientId=c)[0])
                if np.linalg.norm(pos - com) * 100.0 > stop_cm:
                    break
        pos = np.asarray(p.getBasePositionAndOrientation(obj, physicsClientId=c)[0])
        d = float(np.linalg.norm(pos - com) * 100.0)
        if not np.isfinite(d):
            raise FloatingPointError("non-finite object position")
        return d

    def displacement(
        self, hand_vertices: np.ndarray, hand_faces: np.ndarray, object_key: str, parts: Sequence
    ) -> SimResult:
        """ObMan GD for one grasp. hand_vertices : (V, 3); hand_faces : (F, 3); parts as `object_shape`."""
        s = self.settings
        made = (None, None, None)
        try:
            hand, hand_shape, obj, com = self._add_bodies(hand_vertices, hand_faces, object_key, parts)
            made = (hand, hand_shape, obj)
            d = self._run(obj, com, GRAVITY_DIRECTIONS[s.gravity_axis], s.steps, None)
            return SimResult(d, False)
        except (self.p.error, RuntimeError, FloatingPointError):
            return SimResult(s.fail_displacement_cm, True)
        finally:
            self._remove(*made)

    def strict_displacement(
        self, hand_vertices: np.ndarray, hand_faces: np.ndarray, object_key: str, parts: Sequence,
        max_unheld: int | None = None,
    ) -> StrictSimResult:
        """Six gravity directions, `strict_steps` each; the largest displacement decides.

        max_unheld: stop once more than this many directions have moved `stable_cm` or more
        (a caller that needs only "held along at least 6 - max_unheld directions" knows the
        answer then); the directions not simulated are left out of `per_direction_cm`, and
        `stable` is False. Each direction is simulated from the same reset state either way,
        so the directions that are run give the same values as without the stop.
        """
        s = self.settings
        made = (None, None, None)
        try:
            hand, hand_shape, obj, com = self._add_bodies(hand_vertices, hand_faces, object_key, parts)
            made = (hand, hand_shape, obj)
            per, unheld = {}, 0
            for name, direction in GRAVITY_DIRECTIONS.items():
                per[name] = self._run(obj, com, direction, s.strict_steps, s.strict_stop_cm)
                unheld += per[name] >= s.stable_cm
                if max_unheld is not None and unheld > max_unheld:
                    break
            worst = max(per.values())
            return StrictSimResult(worst, per, worst < s.stable_cm, False)
        except (self.p.error, RuntimeError, FloatingPointError):
            return StrictSimResult(s.fail_displacement_cm, {}, False, True)
        finally:
            self._remove(*made)


_SIMULATORS: dict[SimSettings, Simulator] = {}


def get_simulator(settings: SimSettings = SimSettings()) -> Simulator:
    """The process's simulator for these settings (created on first use, then reused)."""
    sim = _SIMULATORS.get(settings)
    if sim is None or sim.client is None:
        sim = _SIMULATORS[settings] = Simulator(settings)
    return sim
