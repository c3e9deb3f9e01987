"""Grip-tested sampling (`generate --hold`): the screened candidates that pass the grip test.

The screen (`grasps.screen`) judges a hand on the resampled cloud alone; whether the hand
would hold the object is the grip test's question (`physics.grip`: the articulated hand
squeezes, gravity from each of six directions in turn). With `hold`, `generate` decodes
`oversample` x N candidates, screens them N at a time in draw order, grip-tests those that
pass the screen in draw order (stopping at the first direction that lets the object go),
and stops once N have held. The kept grasps are the held ones first, in draw order; short
of N, the screened candidates that did not hold follow (draw order), then the closest of the
screen's failures (`screen.screen_score`). grasps.json's `screen.grip` says how many were
tested and held: the first `held` grasps are the ones that held.

The grasps are tested in the mesh's frame, as `regiongrasp metrics` tests them, on the mesh
as the simulator takes it: its V-HACD convex parts
(`objects.cache.convex_parts_of`, kept in the objects cache, 0.5-2 s for a new mesh) with a
mass from its volume (`metrics.holding.holding_object`). Everything is deterministic: the
candidates are the seeded samples and every grip test starts from a fresh world.

Cost, measured on six val objects (2 regions each, N = 10, oversample 32, bundled v12 weights,
2026-12-22): a grip test takes 0.05 s for a grasp that drops and about 0.2 s for one that
holds; a region took 1-15 s (median 3.3 s of grip tests), and 43 of the 120 grasps asked for
held (mugs and cups 10 of 10, a bottle and a large box none), against 11 of 120 of the
default screen's grasps.

Shapes: M candidates, V hand vertices.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.physics.grip import GripSettings


@dataclass(frozen=True, eq=False)
class HoldTarget:
    """The object as the grip test takes it: key (the tester's cache key), shape
    (physics.simulate.ObjectShape), volume (m^3)."""

    key: str
    shape: object
    volume: float


_SHAPES: dict = {}  # (file hash, scale) -> (ObjectShape in the mesh frame, volume): regions of one mesh share it


def hold_target(obj) -> HoldTarget:
    """The grip test's object for a `points.prepare.ObjectInput`, in the mesh's frame (metres), as
    the metrics test it; InputError for a point cloud. The convex parts are made once per mesh
    (file and units) in this process."""
    from regiongrasp_cli.physics.simulate import ObjectShape

    if obj.mesh.is_point_cloud:
        raise InputError("--hold needs a triangle mesh; the object is a point cloud")
    key = f"hold:{obj.mesh.sha256}:{obj.mesh.scale!r}"
    if key not in _SHAPES:
        import trimesh

        from regiongrasp_cli.metrics.holding import forget_objects, held_object_keys, holding_object
        from regiongrasp_cli.objects.cache import convex_parts_of

        vertices = np.asarray(obj.mesh.vertices_m, dtype=np.float64)
        faces = np.asarray(obj.mesh.faces, dtype=np.int64)
        mesh = trimesh.Trimesh(vertices, faces, process=False)
        shape = ObjectShape.from_parts([trimesh.Trimesh(v, f, process=False) for v, f in convex_parts_of(mesh)])
        volume = holding_object(key, vertices, faces, shape).volume
        forget_objects(held_object_keys() - {key})  # drop the mesh's entry: only its volume is needed
        _SHAPES.clear()  # one mesh at a time: a batch runs a mesh's regions one after another
        _SHAPES[key] = (shape, volume)
    shape, volume = _SHAPES[key]
    return HoldTarget(key, shape, volume)


def hold_order(held: np.ndarray, passed: np.ndarray, score: np.ndarray, keep: int) -> np.ndarray:
    """(keep,) candidate indices: the held (M,) bool in draw order, then those that passed the
    screen (M,) but did not hold (dropped, or never tested) in draw order, then the rest by
    score (M,) descending (NaN last), ties in draw order."""
    first = np.flatnonzero(held)
    second = np.flatnonzero(passed & ~held)
    rest = np.flatnonzero(~passed)
    rest = rest[np.argsort(-np.nan_to_num(score[rest], nan=-np.inf), kind="stable")]
    return np.concatenate([first, second, rest])[:keep].astype(np.int64)


def held_hands(sampled, obj, region, asset, hand_model, keep: int, probe: np.ndarray | None,
               target: HoldTarget, settings: GripSettings = GripSettings(),
               on_test: Callable[[int, int, str], None] | None = None):
    """`keep` of the decoded hands (`grasps.sampler.SampledHands`), held ones first, and what
    was done (grasps.json's `screen`). on_test(held, keep, note) after each grip test."""
    import torch

    from regiongrasp_cli.grasps.sampler import SampledHands
    from regiongrasp_cli.grasps.screen import screen_hands, screen_score
    from regiongrasp_cli.metrics.holding import grip_tester
    from regiongrasp_cli.physics.grip import hand_rig

    start = time.perf_counter()
    count = len(sampled.vertices)
    passed = np.zeros(count, bool)
    held = np.zeros(count, bool)
    tested = np.zeros(count, bool)
    score = np.full(count, np.nan)
    weights, axes = np.asarray(asset.weights), np.asarray(asset.joint_axes)
    parents = tuple(int(p) for p in asset.parents)
    tester = grip_tester(settings)
    offset = np.asarray(obj.frame.offset, dtype=np.float64)
    screen_s = grip_s = 0.0
    checked = 0
    for lo in range(0, count, keep):
        ids = np.arange(lo, min(lo + keep, count))
        t0 = time.perf_counter()
        res = screen_hands(sampled.vertices[ids], asset.vertex_sets["thumb_pulp"], obj.points_model,
                           obj.sample.normals, region.point_ids, len(ids), probe, np.asarray(asset.faces), closure=True)
        passed[ids] = res.passed
        score[ids] = screen_score(res.values)
        checked = int(ids[-1]) + 1
        screen_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        todo = ids[res.passed]
        if len(todo):
            with torch.no_grad():
                out = hand_model(rotmats=torch.as_tensor(sampled.rotmats[todo], dtype=torch.float32),
                                 betas=torch.as_tensor(sampled.betas[todo], dtype=torch.float32),
                                 transl=torch.as_tensor(sampled.transl[todo], dtype=torch.float32))
            transforms = out.transforms.numpy().astype(np.float64)
            transforms[..., :3, 3] += offset  # into the mesh frame, where the metrics test the grasps
            for n, i in enumerate(todo):
                vertices = np.asarray(sampled.vertices[i], dtype=np.float64) + offset
                rig = hand_rig(vertices, weights, transforms[n], axes, parents, settings.squeeze_rad)
                tested[i] = True
                held[i] = tester.test(rig, target.key, target.shape, target.volume, stop_on_drop=True).success
                if on_test is not None:
                    on_test(int(held.sum()), keep, f"{int(tested.sum())} tested")
                if held.sum() >= keep:
                    break
        grip_s += time.perf_counter() - t0
        if held.sum() >= keep:
            break
    kept = hold_order(held, passed, score, keep)
    out = SampledHands(sampled.rotmats[kept], sampled.transl[kept], sampled.betas[kept], sampled.vertices[kept])
    meta = {"drawn": count, "checked": checked, "kept_passing": int(passed[kept].sum()),
            "grip": {"tested": int(tested.sum()), "held": int(held[kept].sum())},
            "sample_index": kept.tolist(),
            "timing_s": {"screen": round(screen_s, 4), "grip": round(grip_s, 4),
                         "hold": round(time.perf_counter() - start, 4)}}
    return out, meta
