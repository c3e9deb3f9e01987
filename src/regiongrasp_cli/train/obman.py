"""ObMan (Hasson et al., CVPR 2019) in its published layout, imported for training.

Expected on disk (the dataset zip unpacked, and ShapeNetCore.v2 for the object meshes):

    OBMAN_ROOT/{train,val,test}/meta/00000000.pkl ...   one pickle per rendered sample
    SHAPENET_ROOT/<class_id>/<sample_id>/models/model_normalized.obj

A meta pickle is a dict; the fields used are `verts_3d` (778, 3) the posed MANO hand in
metres, `hand_pose` (45,) MANO axis-angle, `shape` (10,), `affine_transform` (4, 4) and
`obj_scale` (the object in the same frame is affine_transform @ [obj_scale * v_mesh; 1]),
`class_id`, `sample_id`, `side` (right hands only), `obj_path` (the authors' absolute mesh
path, used when no ShapeNet root is given). The meta does not store the hand's global
orientation as MANO parameters (the hand was posed on a SMPL+H body), so it is recovered:
the hand vertices are taken into the object frame (scaled mesh frame) and a rigid fit puts
the MANO hand with the stored pose and shape on them. `hand_pose` is tried as given and
relative to MANO's mean pose, `shape` as given and as zero; the best fit is kept and its
mean vertex error recorded (`q_fit_mm`); samples whose best fit is off by more than
`max_fit_mm` are dropped.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.external import (
    HandInObject, ImportReport, _model, cached_import, fit_rigid, import_grasps, read_pickle_file,
    require_mano_layout, source_key,
)

SPLITS = ("train", "val", "test")
NEEDED = ("verts_3d", "hand_pose", "affine_transform", "obj_scale", "class_id", "sample_id")


def meta_files(root: Path, split: str) -> list[Path]:
    if split not in SPLITS:
        raise InputError(f"ObMan split must be one of {', '.join(SPLITS)}, got {split!r}")
    root = Path(root).expanduser()
    if not root.is_dir():
        raise InputError(f"--obman-root {root} is not a folder")
    meta = root / split / "meta"
    files = sorted(meta.glob("*.pkl")) if meta.is_dir() else []
    if not files:
        raise InputError(f"{root}: no {split}/meta/*.pkl (expected the ObMan layout OBMAN_ROOT/{split}/meta/00000000.pkl)")
    return files


def read_meta(path: Path) -> dict:
    meta = read_pickle_file(path)
    if not isinstance(meta, dict):
        raise InputError(f"{path}: an ObMan meta file holds a dict, this holds a {type(meta).__name__}")
    missing = [k for k in NEEDED if k not in meta]
    if missing:
        raise InputError(f"{path}: not an ObMan meta file (no {', '.join(missing)})")
    return meta


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def object_id(meta: dict) -> str:
    """One id per (ShapeNet model, scale): the object frame is the mesh scaled by obj_scale."""
    return f"{_text(meta['class_id'])}-{_text(meta['sample_id'])}-s{int(round(float(meta['obj_scale']) * 1e5)):d}"


def mesh_path(meta: dict, shapenet_root: Path | None, where: Path) -> Path:
    tried = []
    if shapenet_root is not None:
        p = Path(shapenet_root) / _text(meta["class_id"]) / _text(meta["sample_id"]) / "models" / "model_normalized.obj"
        if p.is_file():
            return p
        tried.append(p)
    if "obj_path" in meta:
        p = Path(_text(meta["obj_path"]))
        if p.suffix == ".pkl":
            p = p.with_suffix(".obj")
        if p.is_file():
            return p
        tried.append(p)
    hint = "" if shapenet_root is not None else " (pass --shapenet-root DIR)"
    raise InputError(f"{where}: object mesh not found: {tried[0] if tried else 'no obj_path'}{hint}")


def obman_grasps(files: list[Path], asset, *, max_fit_mm: float = 5.0) -> tuple[HandInObject, dict[str, tuple[Path, float]], list]:
    """The right-hand samples of `files` as grasps in the object frame, and per object id
    (mesh path, scale). Returns (grasps, objects, metas kept)."""
    require_mano_layout(asset, "ObMan")
    model = _model(asset)
    rest = asset.poses.get("rest")
    mean = np.zeros(45) if rest is None else np.asarray(rest, np.float64)[3:]
    ids, kept, objects, fits = [], [], {}, []
    chunk: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (pose, shape, target): fitted 512 at a time

    def flush():
        if chunk:
            hp, sh, target = (np.stack(x) for x in zip(*chunk))
            fits.append(_best_fit(model, hp, sh, target, mean))
            chunk.clear()

    for path in files:
        meta = read_meta(path)
        if _text(meta.get("side", "right")) != "right":
            continue
        verts = np.asarray(meta["verts_3d"], np.float64)
        affine = np.asarray(meta["affine_transform"], np.float64)
        if verts.shape != (778, 3) or affine.shape != (4, 4) or np.asarray(meta["hand_pose"]).size != 45:
            raise InputError(f"{path}: verts_3d {verts.shape}, affine_transform {affine.shape}: not ObMan's layout")
        inv = np.linalg.inv(affine)
        shape = np.zeros(10)
        given = np.asarray(meta.get("shape", shape), np.float64).reshape(-1)[:10]
        shape[: len(given)] = given
        # the hand taken into the (scaled) mesh frame
        chunk.append((np.asarray(meta["hand_pose"], np.float64).reshape(45), shape, verts @ inv[:3, :3].T + inv[:3, 3]))
        oid = object_id(meta)
        ids.append(oid)
        objects.setdefault(oid, (meta, path))
        kept.append(path)
        if len(chunk) == 512:
            flush()
    flush()
    if not ids:
        raise InputError("the ObMan files hold no right-hand sample")
    err, go, tr, pose, shape = (np.concatenate([f[i] for f in fits]) for i in range(5))
    ok = err * 1000.0 <= max_fit_mm
    if not ok.any():
        raise InputError(f"no ObMan sample fits the MANO hand within {max_fit_mm} mm (best {err.min() * 1000:.1f} mm): "
                         "is --mano-model the MANO_RIGHT.pkl ObMan was made with?")
    sel = np.flatnonzero(ok)
    grasps = HandInObject([ids[i] for i in sel], go[sel].astype(np.float32), pose[sel].astype(np.float32),
                          shape[sel].astype(np.float32), tr[sel].astype(np.float32), (err[sel] * 1000.0).astype(np.float32))
    return grasps, objects, [kept[i] for i in sel]


def _best_fit(model, hp, sh, target, mean):
    """The rigid fit under each reading of the stored pose (as given / relative to MANO's
    mean) and shape (as given / zero); per sample the one with the least vertex error.
    Returns (err (B,), global_orient, transl, hand_pose, betas)."""
    best = None
    for pose in (hp, hp + mean):
        for shape in (sh, np.zeros_like(sh)):
            go, tr, err = fit_rigid(model, pose, shape, target)
            cand = (err, go, tr, pose, shape)
            if best is None:
                best = cand
                continue
            better = err < best[0]
            best = tuple(np.where(better.reshape((-1,) + (1,) * (a.ndim - 1)), a, b) for a, b in zip(cand, best))
    return best


def import_obman(
    root: str | os.PathLike,
    asset,
    *,
    num_points: int,
    region_size: int,
    split: str = "train",
    shapenet_root: str | os.PathLike | None = None,
    seed: int = 0,
    limit: int | None = None,
    max_fit_mm: float = 5.0,
) -> ImportReport:
    """Import ObMan's `split` into a cached grasp dataset; returns where it is and how many
    grasps were read and kept. `limit` takes only the first meta files (a quick look)."""
    import trimesh

    files = meta_files(Path(root), split)[:limit]
    shapenet = Path(shapenet_root).expanduser() if shapenet_root else None
    if shapenet is not None and not shapenet.is_dir():
        raise InputError(f"--shapenet-root {shapenet} is not a folder")
    settings = dict(kind="obman", root=str(Path(root).resolve()), split=split, shapenet=str(shapenet), hand=asset.hand_id,
                    num_points=num_points, region_size=region_size, seed=seed, max_fit_mm=max_fit_mm)

    def build(out: Path):
        grasps, objects, _ = obman_grasps(files, asset, max_fit_mm=max_fit_mm)
        paths = {oid: mesh_path(meta, shapenet, where) for oid, (meta, where) in objects.items()}

        def mesh(oid: str):
            meta = objects[oid][0]
            try:
                m = trimesh.load(paths[oid], force="mesh", skip_materials=True)
            except Exception as exc:  # trimesh raises many kinds on a broken file
                raise InputError(f"{paths[oid]}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
            if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
                raise InputError(f"{paths[oid]}: not a triangle mesh")
            m.apply_scale(float(meta["obj_scale"]))
            return m

        return import_grasps(grasps, mesh, asset, out, num_points=num_points, region_size=region_size, seed=seed,
                             made={"by": "regiongrasp train --dataset obman", **settings, "meta_files": len(files)})

    return cached_import("obman", source_key(files, **settings), build, len(files))
