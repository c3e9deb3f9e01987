"""Grip-tested sampling (`generate --hold`): the screened candidates that pass the grip test.

The screen (`grasps.screen`) judges a hand on the resampled cloud alone; whether the hand
would hold the object is the grip test's question (`physics.grip`: the articulated hand
squeezes, gravity from each of six directions in turn). With `hold`, `generate` decodes
`oversample` x N candidates (`generate.hold_draws`: rounds of the screen's default
oversample x N, the object as given and then turned, as the screen's further rounds),
screens them N at a time in draw order, grip-tests those that
pass the screen in draw order (stopping at the first direction that lets the object go),
and stops once N have held. The kept grasps are the held ones first, in draw order; short
of N, the screened candidates that did not hold follow (draw order), then the closest of the
screen's failures (`screen.screen_score`). grasps.json's `screen.grip` says how many were
tested and held: the first `held` grasps are the ones that held.

The candidates are tested exactly as `regiongrasp metrics` tests a run's grasps: the
candidates of a chunk are written to a temporary run folder and read back
(`rundir.write.write_measurable`, `rundir.read.load_run`), and each is tested from what was
read (`metrics.holding.grip_values` on the hand posed from the stored float32 parameters,
`metrics.shapes.convex_parts` for the object: its V-HACD parts, cached per object). The test
is chaotic near its 2 cm line (a grasp posed from float64 rather than float32 parameters,
1e-8 m apart, was held by one and dropped by the other), so only the very same inputs give
the metrics' verdict. Everything is deterministic: the candidates are the seeded samples and
every grip test starts from a fresh world.

Cost, measured on six val objects (2 regions each, N = 10, oversample 32, bundled v12 weights,
2026-12-22): a grip test takes 0.05 s for a grasp that drops and about 0.2 s for one that
holds; a region took 1-15 s (median 3.3 s of grip tests), and 43 of the 120 grasps asked for
held (mugs and cups 10 of 10, a bottle and a large box none), against 11 of 120 of the
default screen's grasps.

Shapes: M candidates, V hand vertices.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.physics.grip import GripSettings


def check_hold_object(obj) -> None:
    """InputError for a point cloud (`points.prepare.ObjectInput`): the grip test needs a mesh."""
    if obj.mesh.is_point_cloud:
        raise InputError("--hold needs a triangle mesh; the object is a point cloud")


def hold_order(held: np.ndarray, passed: np.ndarray, score: np.ndarray, keep: int) -> np.ndarray:
    """(keep,) candidate indices: the held (M,) bool in draw order, then those that passed the
    screen (M,) but did not hold (dropped, or never tested) in draw order, then the rest by
    score (M,) descending (NaN last), ties in draw order."""
    first = np.flatnonzero(held)
    second = np.flatnonzero(passed & ~held)
    rest = np.flatnonzero(~passed)
    rest = rest[np.argsort(-np.nan_to_num(score[rest], nan=-np.inf), kind="stable")]
    return np.concatenate([first, second, rest])[:keep].astype(np.int64)


class _MeasuredCandidates:
    """Some candidates as the metrics read them: a temporary run folder written and read once."""

    def __init__(self, grasps, settings: GripSettings):
        import shutil
        import tempfile

        from regiongrasp_cli.metrics.holding import (GripSetup, forget_objects, hand_transforms, held_object_keys,
                                                     holding_object, open_hand_joints)
        from regiongrasp_cli.metrics.shapes import convex_parts
        from regiongrasp_cli.rundir.read import load_run
        from regiongrasp_cli.rundir.write import write_measurable

        folder = tempfile.mkdtemp(prefix="regiongrasp-hold-")
        try:
            write_measurable(grasps.run_content(), folder)
            self.run = load_run(folder)
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        self.transforms, why = hand_transforms(self.run)
        if self.transforms is None:
            raise InputError(f"--hold cannot grip-test these hands: {why}")
        shape = convex_parts(self.run, False)
        self.setup = GripSetup(open_hand_joints(), shape, settings)
        key = self.run.object_key
        forget_objects(held_object_keys() - {key})  # one mesh at a time: a batch runs a mesh's regions in turn
        self.object = holding_object(key, self.run.object_vertices, self.run.object_faces, shape)

    def holds(self, k: int) -> bool:
        """Whether candidate k of these holds in all six directions (stops at the first drop)."""
        from regiongrasp_cli.metrics.holding import grip_values

        return grip_values(self.run.vertices[k], self.transforms[k], self.setup, self.run.object_key, self.object,
                           stop_on_drop=True)["grip_success"]


def held_hands(sampled, obj, region, asset, keep: int, probe: np.ndarray | None,
               as_grasps: Callable, settings: GripSettings = GripSettings(),
               on_test: Callable[[int, int, str], None] | None = None):
    """`keep` of the decoded hands (`grasps.sampler.SampledHands`), held ones first, and what
    was done (grasps.json's `screen`). as_grasps(SampledHands) -> `grasps.result.GraspSet`:
    how the run will hold them (so they are tested as its metrics will test them);
    on_test(held, keep, note) after each grip test."""
    from regiongrasp_cli.grasps.sampler import SampledHands
    from regiongrasp_cli.grasps.screen import screen_hands, screen_score

    start = time.perf_counter()
    count = len(sampled.vertices)
    passed = np.zeros(count, bool)
    held = np.zeros(count, bool)
    tested = np.zeros(count, bool)
    score = np.full(count, np.nan)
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
            measured = _MeasuredCandidates(as_grasps(SampledHands(
                sampled.rotmats[todo], sampled.transl[todo], sampled.betas[todo], sampled.vertices[todo])), settings)
            for n, i in enumerate(todo):
                tested[i] = True
                held[i] = measured.holds(n)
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
