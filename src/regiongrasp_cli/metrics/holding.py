"""Does each grasp hold: the Ferrari-Canny epsilon (`physics.closure`) and the grip test
(`physics.grip`) as per-grasp metric values.

- `epsilon`: contacts of the posed hand (vertices within 3 mm of the object's surface or
  inside it, at most 64), friction mu 0.5 as an 8-sided pyramid, torques over the object's
  largest radius from its centre of mass; `force_closure`: epsilon > 0.001.
- `grip_held`: of gravity along +-x, +-y, +-z, the directions in which the articulated,
  squeezing hand keeps the object within 2 cm (0-6); `grip_success`: all six; `grip_max_cm`:
  the largest displacement over the six (cm; a direction stops once the object has moved 2 cm).

The object is the run's object.obj (centre of mass and volume when it is closed; otherwise its
vertices' mean and its convex parts' volume); the grip test's hand is posed by
the hand layer from the run's hand parameters (`hand_transforms`, in the calling process).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from regiongrasp_cli.physics.grip import GripSettings, GripTester

CLOSURE_KEYS = ("epsilon", "force_closure")
GRIP_KEYS = ("grip_held", "grip_success", "grip_max_cm")


@dataclass(frozen=True, eq=False)
class HoldingObject:
    """What the two measures need of one object: its mesh (vertices (V, 3), faces (F, 3),
    metres), centre of mass (3,), largest radius from it (m) and volume (m^3)."""

    vertices: np.ndarray
    faces: np.ndarray
    centre: np.ndarray
    radius: float
    volume: float
    distance: object = None  # the mesh's geometry.distance.MeshDistance, whose tree `surface` shares

    @cached_property
    def surface(self):
        """The mesh's closest-point queries (`geometry.distance.ClosestSurface`), built on first use."""
        from regiongrasp_cli.geometry.distance import ClosestSurface

        return self.distance.closest() if self.distance is not None else ClosestSurface(self.vertices, self.faces)


_OBJECTS: dict[str, HoldingObject] = {}
_TESTERS: dict[GripSettings, GripTester] = {}


def _closed(faces: np.ndarray) -> bool:
    """Every edge shared by exactly two faces, once each way (a closed, consistently oriented mesh)."""
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return False
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    base = int(f.max()) + 1
    key = np.sort(directed[:, 0] * base + directed[:, 1])
    if (key[1:] == key[:-1]).any():
        return False  # a directed edge twice: not consistently oriented, or more than two faces
    rev = np.sort(directed[:, 1] * base + directed[:, 0])
    return bool(np.array_equal(key, rev))  # distinct keys: equal sets iff equal sorted arrays


def mass_properties(vertices: np.ndarray, faces: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed volume (m^3) and centre of mass (3,) of a closed triangle mesh of uniform
    density (the tetrahedra from the origin; the values trimesh gives, without importing it)."""
    v = np.asarray(vertices, dtype=np.float64)
    a, b, c = (v[np.asarray(faces, dtype=np.int64)[:, k]] for k in range(3))
    six = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 x each tetrahedron's signed volume
    volume = float(six.sum() / 6.0)
    centre = (six[:, None] * (a + b + c)).sum(0) / (24.0 * volume) if volume != 0 else v.mean(0)
    return volume, centre


def holding_object(key: str, vertices: np.ndarray, faces: np.ndarray, shape=None, distance=None) -> HoldingObject:
    """The object under `key` (cached per process). Closed: its volume and centre of mass;
    otherwise the vertices' mean as centre (as `physics.closure.object_frame`) and the volume
    of `shape`'s convex parts (physics.simulate.ObjectShape; of the vertices' hull without it).
    distance: the mesh's `MeshDistance` when the caller has one (its tree is shared)."""
    if key not in _OBJECTS:
        from scipy.spatial import ConvexHull

        v = np.ascontiguousarray(vertices, dtype=np.float64)
        f = np.ascontiguousarray(faces, dtype=np.int64)
        volume, centre = mass_properties(v, f) if _closed(f) else (0.0, v.mean(0))
        if volume <= 0:
            centre = v.mean(0)
            hulls = [h for h, _ in shape.hulls] if shape is not None else [v]
            volume = float(sum(ConvexHull(h).volume for h in hulls))
        radius = float(np.linalg.norm(v - centre, axis=1).max())
        _OBJECTS[key] = HoldingObject(v, f, np.asarray(centre), radius, volume, distance)
    return _OBJECTS[key]


def forget_objects(keep) -> None:
    """Drop the cached holding objects whose keys are not in `keep` (their distance trees)."""
    for key in set(_OBJECTS) - set(keep):
        del _OBJECTS[key]


def held_object_keys() -> set:
    """Keys of the holding objects cached in this process."""
    return set(_OBJECTS)


def closure_values(vertices: np.ndarray, obj: HoldingObject) -> dict:
    """epsilon and force_closure of one posed hand (V, 3) on the object."""
    from regiongrasp_cli.physics.closure import find_contacts, force_closure, grasp_epsilon

    con = find_contacts(vertices, obj.surface)
    eps = grasp_epsilon(con.points, con.normals, obj.centre, obj.radius)
    return {"epsilon": float(eps), "force_closure": bool(force_closure(eps))}


@dataclass(frozen=True, eq=False)
class GripSetup:
    """What the grip test needs of a run besides each grasp's hand: the open hand's joints
    (`open_hand_joints()`), the object's convex parts (physics.simulate.ObjectShape) and the
    test's settings."""

    joints: tuple
    shape: object
    settings: GripSettings = GripSettings()


def hand_transforms(run) -> tuple[np.ndarray | None, str]:
    """(K, 16, 4, 4) joint transforms of a run's hands (`rundir.read.RunInput`), posed by the
    hand layer from the stored parameters, and where they came from; None (and why) when the
    hand is not the bundled open hand or the parameters are missing."""
    if not run.hand_id.startswith("open-hand"):
        return None, f"not available for hand '{run.hand_id}'"
    if run.hand_pose is None or run.global_orient is None or run.transl is None:
        return None, "grasps.npz lacks the hand parameters"
    try:
        import torch

        from regiongrasp_cli.hand import HandModel, load_hand
    except ImportError:
        return None, "hand layer not installed"
    model = HandModel(load_hand("open"))
    with torch.no_grad():
        out = model(torch.as_tensor(run.global_orient, dtype=torch.float32),
                    torch.as_tensor(run.hand_pose, dtype=torch.float32),
                    None if run.betas is None else torch.as_tensor(run.betas, dtype=torch.float32),
                    torch.as_tensor(run.transl, dtype=torch.float32))
    gap = float(np.abs(out.vertices.numpy() - run.vertices).max()) if run.num_grasps else 0.0
    if not np.isfinite(gap) or gap > 1e-3:  # float32 parameters: 1e-7 m when they match
        return None, f"the hand parameters do not give the stored vertices (off by {gap * 100:.2g} cm)"
    return out.transforms.numpy().astype(np.float64), "hand layer (open hand)"


def open_hand_joints() -> tuple[np.ndarray, np.ndarray, tuple]:
    """The bundled open hand's skinning weights, joint axes and parents (numpy)."""
    from regiongrasp_cli.hand import load_hand

    asset = load_hand("open")
    return (np.asarray(asset.weights), np.asarray(asset.joint_axes), tuple(int(p) for p in asset.parents))


def grip_tester(settings: GripSettings) -> GripTester:
    """The process's grip tester for these settings (created on first use, then reused)."""
    tester = _TESTERS.get(settings)
    if tester is None or tester.client is None:
        tester = _TESTERS[settings] = GripTester(settings)
    return tester


def grip_values(vertices: np.ndarray, transforms: np.ndarray, setup: GripSetup, key: str,
                obj: HoldingObject, stop_on_drop: bool = False) -> dict:
    """grip_held, grip_success and grip_max_cm of one posed hand: vertices (V, 3), its joint
    transforms (16, 4, 4); the object's shape is cached by the tester under `key`.
    stop_on_drop: stop at the first direction that lets go (grip_success as without; the
    other two then count only the directions tested)."""
    from regiongrasp_cli.physics.grip import hand_rig

    weights, axes, parents = setup.joints
    rig = hand_rig(vertices, weights, transforms, axes, parents, setup.settings.squeeze_rad)
    res = grip_tester(setup.settings).test(rig, key, setup.shape, obj.volume, stop_on_drop=stop_on_drop)
    worst = max(res.displacement_cm.values())
    return {"grip_held": int(sum(res.held.values())), "grip_success": bool(res.success),
            "grip_max_cm": float(worst) if np.isfinite(worst) else None}
