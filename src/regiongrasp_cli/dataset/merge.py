"""Several grasp datasets as one (`regiongrasp merge`): the columns they all have, every row.

Each source is read and validated by `format.read_grasp_dataset` (its hash covers its manifest
and shards). The merged folder holds every grasp of every source, in source order, with the
columns all sources have: a column only some have (a quality value one synthesiser version
records and another does not, `region_anchor` in an imported dataset) is dropped and named in
the manifest's `made.dropped_columns`. Quality meanings are kept for the columns kept.

Objects: library ids need nothing; a source's own meshes (`manifest["objects"]`, paths relative
to its folder) are copied to `meshes/<source index>/` of the merged folder, and its object
clouds (`object_clouds.npz`) into the merged one. An id that two sources give different
geometry (different mesh bytes, different clouds), or that has a cloud in one source and only
a mesh in another, is refused: the merged rows would no longer say which object they grasp.

Every source must hold the same hand (`hand_id`). The folder is written at once, atomically
(`format.write_grasp_dataset`): an error leaves nothing on disk.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.dataset.format import (OBJECT_CLOUDS, GraspArrays, read_grasp_dataset, read_npz,
                                             write_grasp_dataset)
from regiongrasp_cli.errors import InputError


@dataclass(frozen=True)
class MergeSummary:
    """What a merge wrote: rows per source, the columns kept and dropped, objects."""

    out: Path
    rows: tuple[int, ...]
    kept_columns: tuple[str, ...]
    dropped_columns: dict
    objects: int


def _clouds(root: Path, data: GraspArrays) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    name = data.manifest.get("object_clouds")
    if not name:
        return {}
    flat = read_npz(root / Path(name).name)
    ids = sorted({k.rsplit("/", 1)[0] for k in flat})
    try:
        return {oid: (flat[f"{oid}/points"], flat[f"{oid}/normals"]) for oid in ids}
    except KeyError as exc:
        raise InputError(f"{root / OBJECT_CLOUDS}: {exc.args[0]} is missing") from None


def _mesh_path(root: Path, rel: str) -> Path:
    path = (root / rel).resolve()
    if not path.is_file():
        raise InputError(f"{root}: mesh {rel!r} listed in manifest.json is missing")
    return path


def merge_datasets(sources: list[str | os.PathLike], out: str | os.PathLike) -> MergeSummary:
    """Write the grasps of every source dataset folder as one dataset at `out` (must not exist)."""
    out = Path(out)
    if len(sources) < 2:
        raise InputError("merge needs at least two datasets")
    if out.exists():
        raise InputError(f"dataset folder {out} already exists")
    roots = [Path(s) for s in sources]
    datas = [read_grasp_dataset(r) for r in roots]
    seen: dict[str, Path] = {}
    for r, d in zip(roots, datas):
        # the hash covers manifest and shards, not the meshes a manifest lists
        key = str(r.resolve()) if d.manifest.get("objects") else d.dataset_hash
        if key in seen:
            raise InputError(f"{seen[key]} and {r} are the same dataset; each grasp would be there twice")
        seen[key] = r
    hands = {str(d.manifest.get("hand_id", "")) for d in datas}
    if len(hands) != 1:
        raise InputError(f"the datasets hold different hands ({', '.join(sorted(hands))}); merge one hand at a time")
    kept = [k for k in datas[0].arrays if all(k in d.arrays for d in datas)]
    dropped = {str(r): sorted(set(d.arrays) - set(kept)) for r, d in zip(roots, datas) if set(d.arrays) - set(kept)}

    clouds: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    meshes: dict[str, tuple[Path, str]] = {}  # id -> (source file, path in the merged folder)
    cloud_from: dict[str, int] = {}
    for i, (root, data) in enumerate(zip(roots, datas)):
        for oid, (pts, nrm) in _clouds(root, data).items():
            if oid in clouds and not (np.array_equal(clouds[oid][0], pts) and np.array_equal(clouds[oid][1], nrm)):
                raise InputError(f"object {oid!r} has different clouds in {roots[cloud_from[oid]]} and {root}")
            clouds.setdefault(oid, (pts, nrm))
            cloud_from.setdefault(oid, i)
        for oid, rel in (data.manifest.get("objects") or {}).items():
            src = _mesh_path(root, rel)
            if oid in meshes and meshes[oid][0].read_bytes() != src.read_bytes():
                raise InputError(f"object {oid!r} has different meshes in two of the datasets ({meshes[oid][0]}, {src})")
            meshes.setdefault(oid, (src, f"meshes/{i}/{Path(rel).name}"))
    if clouds:
        ids = set().union(*(np.unique(d.arrays["object_id"]).tolist() for d in datas))
        lacking = sorted(ids - set(clouds))
        if lacking:
            raise InputError(f"object {lacking[0]!r} has no cloud, but other objects do "
                             f"({len(lacking)} objects without one); merge datasets that all carry clouds or none")
    names = [p for _, p in meshes.values()]
    if len(set(names)) != len(names):
        raise InputError("two meshes of one dataset share a file name; cannot copy them side by side")

    arrays = {k: np.concatenate([d.arrays[k] for d in datas]) for k in kept}
    quality = {}
    for d in datas:
        for name, meaning in (d.manifest.get("quality") or {}).items():
            if f"q_{name}" in kept:
                quality.setdefault(name, meaning)
    made = {"merged_from": [{"folder": str(r), "num_grasps": int(len(d.arrays["object_id"])),
                             "dataset_hash": d.dataset_hash} for r, d in zip(roots, datas)],
            "dropped_columns": dropped}
    write_grasp_dataset(out, arrays, hand_id=hands.pop(), made=made, quality=quality, object_clouds=clouds or None,
                        objects={oid: rel for oid, (_, rel) in meshes.items()} or None,
                        files={rel: src for src, rel in meshes.values()} or None)
    n_objects = len(np.unique(arrays["object_id"]))
    return MergeSummary(out, tuple(len(d.arrays["object_id"]) for d in datas), tuple(kept), dropped, n_objects)
