"""A dataset from a synth work folder, every grasp re-checked from its stored parameters.

`regiongrasp synth` keeps each object's accepted grasps in `<src>/objects/<id>.npz` as it
goes. `assemble` makes the dataset that training reads from them:

1. margin: rows whose stored `q_grip_max_cm` is not under `FilterConfig.max_grip_cm` are
   dropped without simulating (folders begun before acceptance asked for that margin);
2. re-check: every other row is measured again from its float32 columns, the hand posed
   alone (`synth.holding.recheck`: force closure and all six grip directions); a row is kept
   when its epsilon is above `min_epsilon`, all six directions hold and the largest
   displacement is under the margin. Rows accepted before the synthesiser posed each hand
   alone can fail here: the grip test is chaotic, so a batched pose gave another verdict.
   The re-checked values replace the stored `q_epsilon`, `q_grip_held`, `q_grip_max_cm`.
   Results are kept per object in `<src>/recheck/<id>.npz`, so an interrupted assembly
   resumes and a later one re-uses them (`recheck_folder` alone does this part);
3. the kept rows are written to `dst` as a dataset (`dataset.format.write_grasp_dataset`),
   with the counts in the manifest's `made`.

Library objects only (a `--mesh-dir` folder's objects are not re-created here).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.synth.filters import FilterConfig

RECHECK_DIR = "recheck"
RECHECK_KEYS = ("epsilon", "grip_held", "grip_max_cm")  # per row; NaN where not re-checked


@dataclass(frozen=True)
class AssembleSummary:
    """objects: object files read; rows: grasps they hold; dropped_margin / dropped_recheck:
    rows dropped by each step; kept: rows written; rechecked_now: rows simulated by this call
    (the rest came from earlier calls' results); seconds: this call's wall time."""

    objects: int
    rows: int
    dropped_margin: int
    dropped_recheck: int
    kept: int
    rechecked_now: int
    seconds: float


def _object_files(src: Path) -> list[Path]:
    src = Path(src)
    if not (src / "settings.json").is_file() or not (src / "objects").is_dir():
        raise InputError(f"{src} is not a synth folder (no settings.json and objects/)")
    if (src / "meshes").exists():
        raise InputError(f"{src} was synthesised on --mesh-dir meshes; assemble works on library objects")
    return sorted((src / "objects").glob("*.npz"))


def within_margin(accepted: dict, config: FilterConfig) -> np.ndarray:
    """(M,) bool: rows whose stored largest grip displacement is under the margin."""
    return np.asarray(accepted["q_grip_max_cm"], np.float64) < config.max_grip_cm


def recheck_object(src: Path, object_id: str, accepted: dict, config: FilterConfig, geometry, hand_model) -> dict:
    """{key: (M,) float64} for RECHECK_KEYS of one object's accepted rows, NaN for rows
    outside the margin; read from `<src>/recheck/<id>.npz` when an earlier call made it for
    the same rows, else measured and saved there."""
    import trimesh

    from regiongrasp_cli.outputs import atomic_savez
    from regiongrasp_cli.synth.holding import ObjectHolding, recheck

    path = Path(src) / RECHECK_DIR / f"{object_id}.npz"
    m = len(accepted["object_id"])
    if path.is_file():
        from regiongrasp_cli.dataset.format import read_npz

        stored = read_npz(path)
        if all(k in stored and len(stored[k]) == m for k in RECHECK_KEYS):
            return {k: stored[k] for k in RECHECK_KEYS}
    out = {k: np.full(m, np.nan) for k in RECHECK_KEYS}
    rows = np.flatnonzero(within_margin(accepted, config))
    if len(rows):
        mesh, parts, sdf = geometry(object_id)
        mesh = trimesh.Trimesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces), process=False)
        holding = ObjectHolding.build(object_id, mesh, parts, hand_model, sdf=sdf)
        try:
            for r, (eps, held, worst) in zip(rows, recheck(holding, hand_model, accepted, rows)):
                out["epsilon"][r], out["grip_held"][r], out["grip_max_cm"][r] = eps, held, worst
        finally:
            holding.close()
    path.parent.mkdir(exist_ok=True)
    atomic_savez(path, out)
    return out


def kept_rows(accepted: dict, checked: dict, config: FilterConfig) -> np.ndarray:
    """(M,) bool: rows within the margin whose re-check passes closure and the grip."""
    with np.errstate(invalid="ignore"):
        return (within_margin(accepted, config) & (checked["epsilon"] > config.min_epsilon)
                & (checked["grip_held"] >= config.min_grip_directions) & (checked["grip_max_cm"] < config.max_grip_cm))


def recheck_folder(src: Path, config: FilterConfig = FilterConfig(), geometry=None,
                   progress: Callable | None = None, budget_s: float | None = None,
                   shard: tuple[int, int] = (0, 1)):
    """Re-check every object file of `src` not yet re-checked (resumable); stops starting new
    objects after `budget_s` seconds; `shard` (i, n): only object files i, i+n, ... (in name
    order), so n processes can share the work. -> (list of (object id, accepted, checked),
    rows simulated now, whether every object of the shard is done). progress(done, total,
    object_id)."""
    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.synth import library
    from regiongrasp_cli.synth.run import load_object_result

    files = _object_files(src)[shard[0]::shard[1]]
    geometry = geometry or library.object_geometry
    hand_id = json.loads((Path(src) / "settings.json").read_text()).get("hand_id", "")
    model = HandModel(load_hand("open"))
    if hand_id and hand_id != model.hand_id:
        raise InputError(f"{src} was made with hand {hand_id!r}; assemble re-checks with {model.hand_id!r}")
    t0, now, out = time.perf_counter(), 0, []
    for i, path in enumerate(files):
        oid = path.stem
        accepted = load_object_result(path).accepted
        cached = (Path(src) / RECHECK_DIR / f"{oid}.npz").is_file()
        if not cached and budget_s is not None and time.perf_counter() - t0 > budget_s:
            return out, now, False
        checked = recheck_object(src, oid, accepted, config, geometry, model)
        if not cached:
            now += int(within_margin(accepted, config).sum())
        out.append((oid, accepted, checked))
        if progress:
            progress(i + 1, len(files), oid)
    return out, now, True


def assemble(src: Path, dst: Path, config: FilterConfig = FilterConfig(), geometry=None,
             progress: Callable | None = None) -> AssembleSummary:
    """Re-check `src` (see the module doc) and write the kept rows to the new folder `dst`."""
    from regiongrasp_cli.dataset.format import concat, write_grasp_dataset
    from regiongrasp_cli.synth.run import QUALITY_DOCS

    t0 = time.perf_counter()
    if Path(dst).exists():
        raise InputError(f"{dst} already exists; assemble writes a new dataset folder")
    results, now, _ = recheck_folder(src, config, geometry, progress)
    parts, rows, margin_drop, recheck_drop = [], 0, 0, 0
    for oid, accepted, checked in results:
        m = len(accepted["object_id"])
        inside = within_margin(accepted, config)
        keep = kept_rows(accepted, checked, config)
        rows += m
        margin_drop += int(m - inside.sum())
        recheck_drop += int(inside.sum() - keep.sum())
        if keep.any():
            part = {k: np.asarray(v)[keep] for k, v in accepted.items()}
            for k in RECHECK_KEYS:
                part[f"q_{k}"] = checked[k][keep].astype(np.float32)
            parts.append(part)
    if not parts:
        raise InputError(f"{src}: no grasp passed the re-check")
    settings = json.loads((Path(src) / "settings.json").read_text())
    kept = concat(parts)
    summary = AssembleSummary(len(results), rows, margin_drop, recheck_drop, len(kept["object_id"]), now, 0.0)
    made = {"assembled_from": str(src), "synth_settings": settings.get("config", {}),
            "filters": asdict(config), "assembly": {k: v for k, v in asdict(summary).items() if k != "seconds"},
            "objects_with_grasps": len(set(kept["object_id"].tolist())),
            "assembled": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    write_grasp_dataset(dst, kept, hand_id=settings.get("hand_id", ""), made=made, quality=dict(QUALITY_DOCS))
    return AssembleSummary(**{**asdict(summary), "seconds": time.perf_counter() - t0})
