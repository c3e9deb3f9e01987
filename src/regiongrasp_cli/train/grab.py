"""GRAB (Taheri et al., ECCV 2020) in its published layout, imported for training.

Expected on disk (the unzipped download, as GRAB's own scripts use it):

    GRAB_ROOT/grab/s1 ... s10/<object>_<intent>[_<n>].npz        one sequence each
    GRAB_ROOT/tools/object_meshes/contact_meshes/<object>.ply      object meshes (metres)
    GRAB_ROOT/tools/subject_meshes/{male,female}/s<i>_rhand.ply    each subject's MANO template

A sequence npz holds pickled dicts (read with the restricted unpickler of `train.external`):
`rhand` = {"params": {"global_orient" (T, 3), "fullpose" (T, 45), "transl" (T, 3), ...},
"vtemp": path of the subject's hand template, relative to GRAB_ROOT}, `object` =
{"params": {"global_orient" (T, 3), "transl" (T, 3)}, "object_mesh": path relative to GRAB_ROOT}.
GRAB poses MANO with `flat_hand_mean=True` (fullpose is our hand_pose as it is) and a
subject template instead of betas: the betas here are the least-squares fit of the template
to MANO's shape space (its mean vertex error is recorded as `q_fit_mm`), and transl is
corrected for the shift of the wrist joint between the template and the fitted shape. GRAB's object model places
the mesh as v_world = v_mesh @ R(global_orient) + transl (row vectors), so the object frame
is v = R (v_world - transl). Every `frame_step`-th frame is taken; `import_grasps` then keeps
the frames where the thumb pulp is on the object.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.external import (
    HandInObject, ImportReport, _model, cached_import, change_frame, import_grasps, read_npz_objects,
    require_mano_layout, source_key, wrist_rest,
)


def sequence_files(root: Path) -> list[Path]:
    root = Path(root).expanduser()
    if not root.is_dir():
        raise InputError(f"--grab-root {root} is not a folder")
    files = sorted((root / "grab").glob("s*/*.npz"))
    if not files:
        raise InputError(f"{root}: no grab/s*/*.npz (expected the GRAB layout GRAB_ROOT/grab/s1/<object>_<intent>.npz)")
    return files


def _field(d, key: str, where: str):
    if not isinstance(d, dict) or key not in d:
        raise InputError(f"{where}: not a GRAB sequence (no {key})")
    return d[key]


def _text(value) -> str:
    if isinstance(value, np.ndarray):
        value = value.item()
    return value.decode() if isinstance(value, bytes) else str(value)


def read_sequence(path: Path) -> dict:
    """The parts of a GRAB sequence used here: rhand params and template path, object params
    and mesh path."""
    seq = read_npz_objects(path)
    where = str(path)
    rhand, obj = _field(seq, "rhand", where), _field(seq, "object", where)
    rp, op = _field(rhand, "params", where + " rhand"), _field(obj, "params", where + " object")
    out = {
        "go": np.asarray(_field(rp, "global_orient", where + " rhand.params"), np.float64),
        "pose": np.asarray(_field(rp, "fullpose", where + " rhand.params"), np.float64),
        "transl": np.asarray(_field(rp, "transl", where + " rhand.params"), np.float64),
        "vtemp": _text(_field(rhand, "vtemp", where + " rhand")),
        "obj_go": np.asarray(_field(op, "global_orient", where + " object.params"), np.float64),
        "obj_transl": np.asarray(_field(op, "transl", where + " object.params"), np.float64),
        "mesh": _text(_field(obj, "object_mesh", where + " object")),
    }
    t = len(out["go"])
    for key, width in (("go", 3), ("pose", 45), ("transl", 3), ("obj_go", 3), ("obj_transl", 3)):
        if out[key].shape != (t, width):
            raise InputError(f"{where}: {key} has shape {out[key].shape}, expected ({t}, {width})")
    return out


def fit_betas(asset, template: np.ndarray) -> tuple[np.ndarray, float]:
    """(V, 3) subject template -> betas (10,) least squares in the hand's shape space, and the
    mean vertex error (m) of what the betas leave."""
    nb = min(asset.num_betas, 10)
    delta = (np.asarray(template, np.float64) - asset.v_template).reshape(-1)
    betas = np.zeros(10)
    if nb:
        basis = np.asarray(asset.shapedirs, np.float64)[..., :nb].reshape(-1, nb)
        betas[:nb] = np.linalg.lstsq(basis, delta, rcond=None)[0]
        delta = delta - basis @ betas[:nb]
    return betas, float(np.linalg.norm(delta.reshape(-1, 3), axis=1).mean())


def _load_ply_vertices(path: Path, where: str) -> np.ndarray:
    import trimesh

    if not path.is_file():
        raise InputError(f"{where}: {path} not found (expected GRAB's tools/ folder beside grab/)")
    try:
        return np.asarray(trimesh.load(path, process=False, force="mesh").vertices, np.float64)
    except Exception as exc:
        raise InputError(f"{path}: cannot read the mesh ({type(exc).__name__}: {exc})") from None


def grab_grasps(root: Path, files: list[Path], asset, *, frame_step: int = 10) -> tuple[HandInObject, dict[str, Path]]:
    """Every `frame_step`-th frame of each sequence as a grasp in its object's frame, and the
    object meshes by id."""
    import torch

    from regiongrasp_cli.ops.rotations import axis_angle_to_matrix

    require_mano_layout(asset, "GRAB")
    if frame_step < 1:
        raise InputError(f"--grab-frame-step must be at least 1, got {frame_step}")
    model = _model(asset)
    shapes: dict[str, tuple[np.ndarray, float]] = {}
    parts, meshes = [], {}
    for path in files:
        seq = read_sequence(path)
        vt = root / seq["vtemp"]
        if seq["vtemp"] not in shapes:
            template = _load_ply_vertices(vt, str(path))
            if template.shape != (778, 3):
                raise InputError(f"{vt}: {template.shape[0]} vertices, a MANO template has 778")
            betas, err = fit_betas(asset, template)
            # GRAB turns the hand about the template's own wrist; ours turns about the wrist of the
            # fitted shape: their offset, rotated, is added to transl so the wrists coincide
            offset = np.asarray(asset.j_regressor, np.float64)[0] @ template - wrist_rest(model, betas[None])[0]
            shapes[seq["vtemp"]] = (betas, err, offset)
        betas, shape_err, offset = shapes[seq["vtemp"]]
        mesh = root / seq["mesh"]
        if not mesh.is_file():
            raise InputError(f"{path}: object mesh {mesh} not found (expected GRAB's tools/ folder beside grab/)")
        oid = mesh.stem
        meshes[oid] = mesh
        rows = np.arange(0, len(seq["go"]), frame_step)
        b = np.tile(betas, (len(rows), 1))
        r_o = axis_angle_to_matrix(torch.as_tensor(seq["obj_go"][rows])).numpy()  # (b, 3, 3)
        shift = -np.einsum("bij,bj->bi", r_o, seq["obj_transl"][rows])
        r_h = axis_angle_to_matrix(torch.as_tensor(seq["go"][rows])).numpy()
        transl = seq["transl"][rows] + offset - np.einsum("bij,j->bi", r_h, offset)  # + (I - R_h) offset
        go, tr = change_frame(model, seq["go"][rows], b, transl, r_o, shift)
        parts.append((oid, go, seq["pose"][rows], b, tr, np.full(len(rows), shape_err * 1000.0)))
    ids = [p[0] for p in parts for _ in range(len(p[1]))]
    cat = lambda i: np.concatenate([p[i] for p in parts]).astype(np.float32)  # noqa: E731
    return HandInObject(ids, cat(1), cat(2), cat(3), cat(4), cat(5)), meshes


def import_grab(
    root: str | os.PathLike,
    asset,
    *,
    num_points: int,
    region_size: int,
    frame_step: int = 10,
    seed: int = 0,
) -> ImportReport:
    """Import GRAB's sequences (right hand) into a cached grasp dataset."""
    import trimesh

    root = Path(root).expanduser()
    files = sequence_files(root)
    settings = dict(kind="grab", root=str(root.resolve()), hand=asset.hand_id, num_points=num_points,
                    region_size=region_size, frame_step=frame_step, seed=seed)

    def build(out: Path):
        grasps, meshes = grab_grasps(root, files, asset, frame_step=frame_step)

        def mesh(oid: str):
            try:
                m = trimesh.load(meshes[oid], force="mesh")
            except Exception as exc:
                raise InputError(f"{meshes[oid]}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
            if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
                raise InputError(f"{meshes[oid]}: not a triangle mesh")
            return m

        return import_grasps(grasps, mesh, asset, out, num_points=num_points, region_size=region_size, seed=seed,
                             made={"by": "regiongrasp train --dataset grab", **settings, "sequences": len(files)})

    return cached_import("grab", source_key(files, **settings), build, len(files))
