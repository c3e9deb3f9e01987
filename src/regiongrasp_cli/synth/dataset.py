"""The grasp dataset format ("regiongrasp-grasps/1"): writer and loader.

A dataset is a folder:

- `manifest.json`: {"format": "regiongrasp-grasps/1", "hand_id", "num_grasps",
  "shards": [{"file", "num_grasps", "objects"}...], "made": {how it was made: command,
  seed, version, settings, seconds}, "quality": {name: meaning}};
- `shard-00000.npz` ...: M grasps each, arrays (object frame, metres, float32):
  `object_id (M,) str`, `global_orient (M, 3)`, `hand_pose (M, 45)` axis-angle (MANO
  layout), `betas (M, 10)`, `transl (M, 3)`, `region_center (M, 3)` (the target surface
  point the thumb was driven to: a point of the object's 2048-point sample),
  `region_anchor (M,) int` (its index in that sample, `points.prepare.prepare_object(seed=0)`),
  `region_size (M,) int` (patches), `grasp_type (M,) int` (index into
  `synth.hand.GRASP_TYPES`), and `q_<name> (M,) float32` quality values (`synth.filters`).
The object transform is the identity: objects are used in their own library frame.
Region points are recomputed from `region_center` with `points.region.select_region`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.outputs import atomic_write_bytes

FORMAT = "regiongrasp-grasps/1"
ARRAYS = ("object_id", "global_orient", "hand_pose", "betas", "transl", "region_center", "region_anchor",
          "region_size", "grasp_type")


def atomic_save_npz(path: Path, arrays: dict) -> None:
    """np.savez_compressed to `path` atomically (no pickled objects: strings as unicode)."""
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(Path(path), buf.getvalue())


def empty_arrays(quality_names) -> dict:
    """Zero-length arrays of every dataset column."""
    out = {
        "object_id": np.zeros(0, dtype="<U64"),
        "global_orient": np.zeros((0, 3), np.float32),
        "hand_pose": np.zeros((0, 45), np.float32),
        "betas": np.zeros((0, 10), np.float32),
        "transl": np.zeros((0, 3), np.float32),
        "region_center": np.zeros((0, 3), np.float32),
        "region_anchor": np.zeros(0, np.int64),
        "region_size": np.zeros(0, np.int64),
        "grasp_type": np.zeros(0, np.int64),
    }
    for name in quality_names:
        out[f"q_{name}"] = np.zeros(0, np.float32)
    return out


def concat(parts: list[dict]) -> dict:
    """Concatenate dataset column dicts with the same keys."""
    keys = list(parts[0])
    return {k: np.concatenate([p[k] for p in parts]) for k in keys}


def read_npz(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def write_manifest(folder: Path, hand_id: str, made: dict, quality: dict) -> dict:
    """(Re)write manifest.json from the shard files present in `folder`, atomically."""
    folder = Path(folder)
    shards = []
    total = 0
    for path in sorted(folder.glob("shard-*.npz")):
        arr = read_npz(path)
        n = int(len(arr["object_id"]))
        shards.append({"file": path.name, "num_grasps": n, "objects": int(len(np.unique(arr["object_id"])))})
        total += n
    manifest = {"format": FORMAT, "hand_id": hand_id, "num_grasps": total, "shards": shards, "made": made,
                "quality": quality}
    atomic_write_bytes(folder / "manifest.json", (json.dumps(manifest, indent=2) + "\n").encode())
    return manifest


def load_grasps(folder: str | os.PathLike) -> dict:
    """All grasps of a dataset folder as one dict of arrays (see the module docstring).

    Raises InputError for a folder without a manifest or of another format.
    """
    folder = Path(folder)
    mpath = folder / "manifest.json"
    if not mpath.is_file():
        raise InputError(f"{folder}: no manifest.json (not a grasp dataset)")
    manifest = json.loads(mpath.read_text())
    if manifest.get("format") != FORMAT:
        raise InputError(f"{mpath}: format {manifest.get('format')!r}, expected {FORMAT!r}")
    parts = [read_npz(folder / s["file"]) for s in manifest["shards"]]
    parts = [p for p in parts if len(p["object_id"])]
    out = concat(parts) if parts else empty_arrays([n[2:] for n in read_npz(folder / manifest["shards"][0]["file"])
                                                   if n.startswith("q_")] if manifest["shards"] else [])
    out["manifest"] = manifest
    return out
