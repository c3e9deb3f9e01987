"""The grasp dataset format ("regiongrasp-grasps/1"): its one writer, reader and validation.

Written by `regiongrasp synth` (shard by shard, resumable) and by the ObMan / GRAB importers
(`train.external`, all at once); read by training, pretraining and the evaluation scripts.

A dataset is a folder:

- `manifest.json`: {"format": "regiongrasp-grasps/1", "hand_id", "num_grasps",
  "shards": [{"file", "num_grasps", "objects"}...], "made": {how it was made: command,
  seed, version, settings, seconds}, "quality": {name: meaning}}, optional "objects":
  {object_id: mesh path relative to the folder}, optional "object_clouds": "object_clouds.npz";
- `shard-00000.npz` ...: M grasps each, arrays (object frame, metres, float32):
  `object_id (M,) str`, `global_orient (M, 3)`, `hand_pose (M, 45)` axis-angle (MANO
  layout), `betas (M, 10)`, `transl (M, 3)`, `region_center (M, 3)` (the thumb-contact point
  on the object surface: a point of the object's 2048-point sample), `region_size (M,) int`
  (patches), optional `region_anchor (M,) int` (its index in that sample,
  `points.prepare.prepare_object(seed=0)`), optional `grasp_type (M,) int` (index into
  `fitting.hand.GRASP_TYPES`), and `q_<name> (M,) float32` quality values;
- `object_clouds.npz` (optional): `<object_id>/points (N, 3)`, `<object_id>/normals (N, 3)`:
  each object's resampled surface, so training needs no meshes.

The object transform is the identity: objects are used in their own frame. Region points
are recomputed from `region_center` with `points.region`. Shard files hold no pickled
objects (strings are unicode arrays) and are read with `allow_pickle=False`.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.inputs import read_json
from regiongrasp_cli.limits import check_npz
from regiongrasp_cli.outputs import atomic_savez, atomic_write_bytes

FORMAT = "regiongrasp-grasps/1"
# column -> trailing shape (None: any); every grasp has these
REQUIRED = {
    "object_id": None, "global_orient": (3,), "hand_pose": (45,), "betas": (10,), "transl": (3,),
    "region_center": (3,), "region_size": (),
}
# written by the synthesiser: the target's index in the 2048-point sample, the grasp type
OPTIONAL = {"region_anchor": (), "grasp_type": ()}
INT_COLUMNS = ("region_size", "region_anchor", "grasp_type")
OBJECT_CLOUDS = "object_clouds.npz"


@dataclass(frozen=True)
class GraspArrays:
    """All grasps of a dataset in memory (arrays as in the shards, concatenated)."""

    arrays: dict[str, np.ndarray]
    manifest: dict
    dataset_hash: str  # sha256 (16 hex) over manifest.json and every shard file

    @property
    def num_grasps(self) -> int:
        return len(self.arrays["object_id"])


def check_arrays(arrays: dict, where: str) -> None:
    """InputError naming `where` unless `arrays` are dataset columns of one length M."""
    missing = sorted(set(REQUIRED) - set(arrays))
    if missing:
        raise InputError(f"{where}: missing arrays {', '.join(missing)}")
    m = len(arrays["object_id"])
    for key, value in arrays.items():
        if key not in REQUIRED and key not in OPTIONAL and not key.startswith("q_"):
            raise InputError(f"{where}: unexpected array {key!r} (quality values are named q_<name>)")
        value = np.asarray(value)
        if len(value) != m:
            raise InputError(f"{where}: {key} has {len(value)} rows, object_id has {m}")
        shape = REQUIRED.get(key, OPTIONAL.get(key, ()))
        if shape is not None and value.shape[1:] != shape:
            raise InputError(f"{where}: {key} must be (M, {', '.join(map(str, shape))}), got {value.shape}")
        # quality values may be NaN (not measured, e.g. synthesis without simulation)
        if value.dtype.kind == "f" and not key.startswith("q_") and not np.isfinite(value).all():
            raise InputError(f"{where}: {key} has non-finite values")


def column_dtype(key: str, value: np.ndarray) -> np.ndarray:
    """A column as stored: object_id unicode, index columns int64, everything else float32."""
    if key == "object_id":
        return np.asarray(value).astype(str)
    if key in INT_COLUMNS:
        return np.asarray(value, np.int64)
    return np.asarray(value, np.float32)


def empty_arrays(quality_names) -> dict:
    """Zero-length arrays of every column the synthesiser writes."""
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
    """Concatenate column dicts with the same keys."""
    keys = list(parts[0])
    return {k: np.concatenate([p[k] for p in parts]) for k in keys}


def read_npz(path: Path) -> dict:
    """Every array of an npz file, refusing pickled objects (one-line InputError)."""
    import zipfile

    check_npz(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(f"{path}: not a readable npz file ({str(exc).splitlines()[0]})") from None


def write_manifest(folder: Path, hand_id: str, made: dict, quality: dict, extra: dict | None = None) -> dict:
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
    manifest.update(extra or {})
    atomic_write_bytes(folder / "manifest.json", (json.dumps(manifest, indent=2) + "\n").encode())
    return manifest


def write_grasp_dataset(
    root: str | os.PathLike,
    arrays: dict[str, np.ndarray],
    *,
    hand_id: str,
    made: dict,
    quality: dict | None = None,
    shard_size: int = 10000,
    object_clouds: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    objects: dict[str, str] | None = None,
    files: dict[str, Path] | None = None,
) -> Path:
    """Write a whole dataset folder at once, atomically (a temporary folder renamed into place).

    object_clouds: {object_id: (points (N, 3), normals (N, 3))}; objects: {object_id: mesh path
    relative to `root`}; files: {path relative to `root`: a file copied there} (the meshes
    `objects` lists)."""
    root = Path(root)
    if root.exists():
        raise InputError(f"dataset folder {root} already exists")
    check_arrays(arrays, "arrays")
    m = len(arrays["object_id"])
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", dir=root.parent))
    try:
        for i, start in enumerate(range(0, max(m, 1), shard_size)):
            part = {k: column_dtype(k, v[start : start + shard_size]) for k, v in arrays.items()}
            atomic_savez(tmp / f"shard-{i:05d}.npz", part)
        for rel, src in (files or {}).items():
            dst = tmp / rel
            if tmp.resolve() not in dst.resolve().parents:
                raise InputError(f"dataset file {rel!r} would lie outside the folder")
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
        extra = {}
        if object_clouds:
            flat = {}
            for oid, (pts, nrm) in object_clouds.items():
                flat[f"{oid}/points"] = np.asarray(pts, np.float32)
                flat[f"{oid}/normals"] = np.asarray(nrm, np.float32)
            atomic_savez(tmp / OBJECT_CLOUDS, flat)
            extra["object_clouds"] = OBJECT_CLOUDS
        if objects:
            extra["objects"] = dict(objects)
        write_manifest(tmp, hand_id, made, dict(quality or {}), extra)
        os.replace(tmp, root)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return root


def read_manifest(root: str | os.PathLike) -> dict:
    """manifest.json of a dataset folder (`inputs.read_json`), checked to be this format."""
    path = Path(root) / "manifest.json"
    if not path.is_file():
        raise InputError(f"{root} is not a grasp dataset (no manifest.json)")
    manifest = read_json(path)
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else None
        raise InputError(f"{path}: format {got!r}, expected {FORMAT!r}")
    return manifest


def read_grasp_dataset(root: str | os.PathLike) -> GraspArrays:
    """Read and validate a dataset folder; the hash covers the manifest and every shard."""
    root = Path(root)
    manifest = read_manifest(root)
    digest = hashlib.sha256((root / "manifest.json").read_bytes())
    parts: dict[str, list[np.ndarray]] = {}
    for entry in manifest.get("shards", []):
        # shards are listed as {"file", "num_grasps", "objects"}; plain names are read too
        name = entry.get("file", "") if isinstance(entry, dict) else str(entry)
        path = root / name
        if not path.is_file() or Path(name).name != name:
            raise InputError(f"{root}: shard {name!r} is missing")
        digest.update(path.read_bytes())
        try:
            data = read_npz(path)
        except (OSError, ValueError) as exc:
            raise InputError(f"{path}: not a readable shard ({exc})") from None
        check_arrays(data, str(path))
        if parts and set(data) != set(parts):
            differ = sorted(set(data) ^ set(parts))
            raise InputError(f"{path}: its columns differ from the first shard's ({', '.join(differ)})")
        for k, v in data.items():
            parts.setdefault(k, []).append(v)
    if not parts:
        raise InputError(f"{root}: the dataset has no shards")
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    if len(arrays["object_id"]) != manifest.get("num_grasps"):
        raise InputError(f"{root / 'manifest.json'}: num_grasps {manifest.get('num_grasps')} but shards hold "
                         f"{len(arrays['object_id'])}")
    return GraspArrays(arrays, manifest, digest.hexdigest()[:16])
