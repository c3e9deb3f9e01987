"""Synthesise a dataset: the shard's objects one by one (`synth.synthesise`), resumable.

Resumability: each finished object's result is written atomically to
`objects/<object_id>.npz` under the output folder; a rerun skips objects with a result. A
kill loses at most the object in flight. When all of a shard's objects are done its shard
file `shard-<i>.npz` and the manifest are written.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.dataset.format import concat, empty_arrays, read_npz
from regiongrasp_cli.outputs import atomic_savez
from regiongrasp_cli.synth.filters import FILTER_NAMES, QUALITY_NAMES
from regiongrasp_cli.synth.synthesise import ObjectResult, SynthConfig, synthesise_object


def save_object_result(path: Path, result: ObjectResult) -> None:
    """One object's result, atomically: accepted columns + `cand_*` candidate columns."""
    arrays = dict(result.accepted)
    arrays.update({f"cand_{k}": v for k, v in result.candidates.items()})
    arrays["seconds"] = np.array(result.seconds)
    arrays["optim_seconds"] = np.array(result.optim_seconds)
    atomic_savez(path, arrays)


def load_object_result(path: Path) -> ObjectResult:
    arr = read_npz(path)
    accepted = {k: v for k, v in arr.items() if not k.startswith("cand_") and k not in ("seconds", "optim_seconds")}
    candidates = {k[5:]: v for k, v in arr.items() if k.startswith("cand_")}
    return ObjectResult(accepted, candidates, float(arr["seconds"]), float(arr["optim_seconds"]))


def acceptance_rates(failed: np.ndarray) -> dict[str, dict[str, float]]:
    """Per filter, in order: candidates reaching it, passing it, and the pass rates (of
    those reaching it, of all candidates). failed (K,) str: first failed filter or ""."""
    total = len(failed)
    remaining = total
    out = {}
    for name in FILTER_NAMES:
        passed = remaining - int(np.count_nonzero(failed == name))
        out[name] = {"reached": remaining, "passed": passed,
                     "rate_of_reached": passed / remaining if remaining else float("nan"),
                     "rate_of_all": passed / total if total else float("nan")}
        remaining = passed
    return out


@dataclass(frozen=True)
class RunSummary:
    """out : the dataset folder; objects : objects in this shard; done_before : of which
    skipped (finished by an earlier run); accepted : grasps in this shard; candidates : tried;
    rates : per filter (see `acceptance_rates`); seconds : this run's wall time;
    synth_seconds : summed per-object synthesis time of every object of the shard (earlier
    runs included)."""

    out: str
    objects: int
    done_before: int
    accepted: int
    candidates: int
    rates: dict
    seconds: float
    synth_seconds: float

    @property
    def grasps_per_second(self) -> float:
        return self.accepted / self.synth_seconds if self.synth_seconds > 0 else float("nan")


def same_settings(before: dict, now: dict) -> bool:
    """Whether a run folder's settings.json (`before`) matches this run's (`now`). A config
    option that `before` lacks, at any depth, counts as matching when `now` has it at its
    default (options added since that folder was made, left off, e.g. betas_std or
    optim.project_limits), so such folders still resume."""
    defaults = json.loads(json.dumps(SynthConfig().as_dict()))
    return {**before, "config": _fill_defaults(before.get("config", {}), now.get("config", {}), defaults)} == now


def _fill_defaults(old: dict, now: dict, defaults: dict) -> dict:
    out = dict(old)
    for key, value in now.items():
        if key not in out and defaults.get(key) == value:
            out[key] = value
        elif isinstance(value, dict) and isinstance(out.get(key), dict) and isinstance(defaults.get(key), dict):
            out[key] = _fill_defaults(out[key], value, defaults[key])
    return out


def parse_shard(text: str) -> tuple[int, int]:
    """'i/n' -> (i, n) with 0 <= i < n; InputError otherwise."""
    from regiongrasp_cli.errors import InputError

    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise InputError(f"--shard must look like i/n (e.g. 0/4), got {text!r}") from None
    if n < 1 or not 0 <= i < n:
        raise InputError(f"--shard {text}: need 0 <= i < n")
    return i, n


def shard_objects(ids: list[str], shard: tuple[int, int]) -> list[str]:
    """The ids shard (i, n) works on: every n-th, starting at i."""
    i, n = shard
    return ids[i::n]


def run_synth(
    out: Path,
    object_ids: list[str],
    geometry,
    config: SynthConfig = SynthConfig(),
    shard: tuple[int, int] = (0, 1),
    hand_name: str = "open",
    made: dict | None = None,
    progress=None,
    manifest_extra: Callable[[], dict] | None = None,
    new_regions: dict | None = None,
    settings_extra: dict | None = None,
) -> RunSummary:
    """Synthesise the shard's objects into `out` (resumable), then write its shard file and
    the manifest.

    object_ids: the full object list (all shards); geometry(id) -> (mesh, convex parts) or
    (mesh, convex parts, sdf grid) (without a grid, `Scene.build` makes one);
    progress(event, **info): optional callback ("object_start", "batch", "object_done");
    manifest_extra() -> more manifest keys, read when the manifest is written (e.g. the
    "objects" of a mesh folder's dataset, `synth.meshdir.manifest_objects`); new_regions:
    {id: `synthesise.NewRegions`} for objects that get grasps on new regions only
    (`synth.regions`); settings_extra: more keys of settings.json (a resumed run must match).
    """

    from regiongrasp_cli.fitting.hand import FitHand
    from regiongrasp_cli.fitting.scene import Scene
    from regiongrasp_cli.dataset.format import FORMAT, write_manifest
    from regiongrasp_cli.hand import load_hand

    t0 = time.perf_counter()
    out = Path(out)
    state = out / "objects"
    state.mkdir(parents=True, exist_ok=True)
    ids = shard_objects(object_ids, shard)
    hand = FitHand.from_asset(load_hand(hand_name))
    settings_path = out / "settings.json"
    settings = {"format": FORMAT, "hand_id": hand.hand_id, "config": config.as_dict(), **(settings_extra or {})}
    if settings_path.exists():
        before = json.loads(settings_path.read_text())
        if not same_settings(before, json.loads(json.dumps(settings))):
            from regiongrasp_cli.errors import InputError

            raise InputError(f"{out} holds a run with other settings (see {settings_path}); use a new --out")
    else:
        from regiongrasp_cli.outputs import atomic_write_bytes

        atomic_write_bytes(settings_path, (json.dumps(settings, indent=2) + "\n").encode())
    done_before = 0
    results = []
    for n, oid in enumerate(ids):
        path = state / f"{oid}.npz"
        if path.exists():
            done_before += 1
            results.append(load_object_result(path))
            if progress:
                progress("object_done", object_id=oid, index=n, total=len(ids), accepted=len(results[-1].accepted["object_id"]), skipped=True)
            continue
        if progress:
            progress("object_start", object_id=oid, index=n, total=len(ids))
        mesh, parts, *sdf = geometry(oid)
        scene = Scene.build(oid, mesh, sdf=sdf[0] if sdf else None)
        res = synthesise_object(
            scene, hand, parts, config,
            on_batch=(lambda a, c, oid=oid: progress("batch", object_id=oid, accepted=a, tried=c)) if progress else None,
            new_regions=(new_regions or {}).get(oid),
        )
        save_object_result(path, res)
        results.append(res)
        if progress:
            progress("object_done", object_id=oid, index=n, total=len(ids), accepted=len(res.accepted["object_id"]), skipped=False)
    accepted = concat([r.accepted for r in results]) if results else empty_arrays(QUALITY_NAMES)
    failed = np.concatenate([r.candidates["failed"] for r in results]) if results else np.zeros(0, "<U16")
    atomic_savez(out / f"shard-{shard[0]:05d}.npz", accepted)
    synth_seconds = float(sum(r.seconds for r in results))
    rates = acceptance_rates(failed)
    from regiongrasp_cli.outputs import atomic_write_bytes

    report = {"shard": list(shard), "objects": len(ids), "accepted": int(len(accepted["object_id"])),
              "candidates": int(len(failed)), "synth_seconds": synth_seconds, "rates": rates}
    atomic_write_bytes(out / f"shard-{shard[0]:05d}.json", (json.dumps(report, indent=2) + "\n").encode())
    reports = [json.loads(p.read_text()) for p in sorted(out.glob("shard-*.json"))]
    made = dict(made or {})
    made.update({
        "config": config.as_dict(),
        "shards_total": shard[1],
        "shards_done": [r["shard"][0] for r in reports],
        "synth_seconds": float(sum(r["synth_seconds"] for r in reports)),
        "candidates": int(sum(r["candidates"] for r in reports)),
    })
    write_manifest(out, hand.hand_id, made, dict(QUALITY_DOCS), manifest_extra() if manifest_extra else None)
    return RunSummary(str(out), len(ids), done_before, int(len(accepted["object_id"])), int(len(failed)), rates,
                      time.perf_counter() - t0, synth_seconds)


QUALITY_DOCS = {
    "thumb_sd_mm": "signed distance of the closest thumb-pulp vertex to the object (mm, negative inside)",
    "thumb_region": "1 when strict region contact holds (pulp vertex within 5 mm, nearest sample point in the region)",
    "cr": "the paper's condition ratio of the thumb pulp (fraction)",
    "fingers": "number of index/middle/ring/little fingers with a vertex within 5 mm",
    "joint_violation_rad": "sum of joint angles outside the anatomical limits (radians)",
    "self_pen_mm": "finger capsule overlap (mm)",
    "depth_cm": "penetration depth: deepest hand vertex inside the object (cm)",
    "volume_cm3": "interpenetration volume, 1 mm grid, sealed hand (cm^3)",
    "epsilon": "Ferrari-Canny epsilon of the hand's contacts (within 3 mm, mu 0.5, 8-sided pyramids); > 0.001 is force closure",
    "contacts": "number of hand contacts the epsilon was computed from (at most 64)",
    "grip_held": "gravity directions of +-x, +-y, +-z the grip test held the object along (squeezing hand, friction 0.8, < 2 cm)",
    "grip_max_cm": "largest object displacement over the grip test's directions (cm; a direction stops at 2 cm)",
}
