"""Published hand-object datasets (ObMan, GRAB) imported into the grasp dataset format.

The importers (`train.obman`, `train.grab`) turn each dataset's own records into grasps in the
object's frame, `HandInObject`; `import_grasps` then does what synthesis does for its own data:
samples each object's surface once (the N-point cloud training uses), keeps a grasp only when
some thumb-pulp vertex lies between 2 mm inside and 5 mm outside the object (the reference
implementation's rule), sets the region centre to the object surface point nearest the
thumb pulp (snapped to the cloud), and writes a "regiongrasp-grasps/1" folder with
`object_clouds.npz`. Imports are kept in the user cache, keyed by the source files, the hand,
N and the settings, so a second `train` reuses them.

Both datasets store Python objects (ObMan: a pickle per sample; GRAB: npz files whose members
are pickled dicts). They are read with `SafeUnpickler`, the MANO file's restricted unpickler:
numpy arrays, dtypes, scalars and plain containers only; any other global is refused.

Shapes: B grasps, V hand vertices, P thumb-pulp vertices, N cloud points.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand.mano import ManoUnpickler, _ArrayStub, _SparseStub
from regiongrasp_cli.tolerances import CONTACT_INSIDE_M, CONTACT_M

IMPORT_VERSION = 1  # bump when the conversion changes: old imports are then not reused
CONTACT_WINDOW_M = (-CONTACT_INSIDE_M, CONTACT_M)  # thumb-pulp signed distance kept: 2 mm inside .. 5 mm outside


class SafeUnpickler(ManoUnpickler):
    """The MANO file's restricted unpickler, with messages naming the file being read."""

    what = "the file"

    def find_class(self, module: str, name: str):
        try:
            return super().find_class(module, name)
        except InputError:
            raise InputError(f"refusing to load {self.what}: it names {module}.{name}, which is not an array type") from None


def _plain(value):
    """chumpy / sparse stand-ins -> arrays, recursively through dicts, lists and tuples."""
    if isinstance(value, (_ArrayStub, _SparseStub)):
        return value.array()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, np.ndarray) and value.dtype.hasobject:
        flat = [_plain(v) for v in value.ravel().tolist()]
        out = np.empty(len(flat), dtype=object)
        out[:] = flat
        return out.reshape(value.shape)
    return value


def safe_unpickle(data: bytes, what: str):
    """Unpickle `data` allowing only array-holding globals; InputError naming `what` otherwise."""
    unpickler = SafeUnpickler(io.BytesIO(data), encoding="latin1")
    unpickler.what = what
    try:
        return _plain(unpickler.load())
    except InputError:
        raise
    except Exception as exc:  # a corrupt or truncated pickle
        raise InputError(f"cannot read {what}: {type(exc).__name__}: {exc}") from None


def read_pickle_file(path: Path):
    """A pickle file's contents, read with `safe_unpickle`."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    return safe_unpickle(data, str(path))


def read_npz_objects(path: Path) -> dict:
    """An npz file's members; plain arrays are read with allow_pickle=False, object arrays
    (pickled, as GRAB stores its dicts) with `safe_unpickle`. 0-d object arrays become their item."""
    out = {}
    try:
        with zipfile.ZipFile(path) as zf:
            for member in zf.namelist():
                if not member.endswith(".npy"):
                    continue
                with zf.open(member) as fp:
                    raw = io.BytesIO(fp.read())
                version = np.lib.format.read_magic(raw)
                header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                _, _, dtype = header(raw)
                if dtype.hasobject:
                    value = safe_unpickle(raw.read(), f"{path}:{member}")
                    if isinstance(value, np.ndarray) and value.shape == ():
                        value = value.item()
                else:
                    raw.seek(0)
                    value = np.lib.format.read_array(raw, allow_pickle=False)
                out[member[:-4]] = value
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable npz file ({exc})") from None
    return out


@dataclass(frozen=True)
class HandInObject:
    """Grasps in their object's frame, MANO layout (B rows): hand_pose is full axis-angle with
    the hand model's zero pose (MANO's template, `flat_hand_mean=True`) at zero."""

    object_id: list[str]  # (B,)
    global_orient: np.ndarray  # (B, 3)
    hand_pose: np.ndarray  # (B, 45)
    betas: np.ndarray  # (B, 10)
    transl: np.ndarray  # (B, 3)
    fit_error_mm: np.ndarray  # (B,) mean vertex error of the parameters against the source (0 if exact)


def require_mano_layout(asset, dataset: str) -> None:
    if asset.num_vertices != 778:
        raise InputError(f"{dataset} holds MANO parameters: train it with --hand mano --mano-model PATH "
                         f"(this hand has {asset.num_vertices} vertices)")


def _model(asset):
    from regiongrasp_cli.hand import HandModel

    return HandModel(asset)


def pose_hands(model, global_orient, hand_pose, betas, transl, vertex_ids=None) -> np.ndarray:
    """(B, 3), (B, 45), (B, 10), (B, 3) numpy -> vertices (B, V, 3) float64 (only
    `vertex_ids` when given: (B, len(vertex_ids), 3)), posed in chunks of 256."""
    import torch

    out = []
    nb = model.num_betas
    with torch.no_grad():
        for s in range(0, len(hand_pose), 256):
            sl = slice(s, s + 256)
            f = lambda x: torch.as_tensor(np.asarray(x[sl], np.float32))  # noqa: E731
            b = f(betas)[:, :nb] if nb else None
            v = model(global_orient=f(global_orient), hand_pose=f(hand_pose), betas=b, transl=f(transl)).vertices
            out.append((v if vertex_ids is None else v[:, vertex_ids]).double().numpy())
    n = model.num_vertices if vertex_ids is None else len(vertex_ids)
    return np.concatenate(out) if out else np.zeros((0, n, 3))


def wrist_rest(model, betas: np.ndarray) -> np.ndarray:
    """(B, 10) -> (B, 3): the wrist joint at rest, the point global_orient turns about."""
    zeros = np.zeros((len(betas), 3))
    import torch

    nb = model.num_betas
    with torch.no_grad():
        b = torch.as_tensor(np.asarray(betas, np.float32))[:, :nb] if nb else None
        out = model(hand_pose=torch.zeros(len(betas), 45), betas=b, transl=torch.as_tensor(zeros, dtype=torch.float32))
    return out.joints[:, 0].double().numpy()


def change_frame(model, global_orient, betas, transl, rot: np.ndarray, shift: np.ndarray):
    """Hand parameters after moving the hand by x -> rot @ x + shift.

    rot (B, 3, 3) or (3, 3), shift (B, 3) or (3,); returns (global_orient (B, 3), transl (B, 3)).
    A posed vertex is R_h (v - J0) + J0 + transl, so the moved hand has R' = rot R_h and
    transl' = rot (J0 + transl) + shift - J0."""
    import torch

    from regiongrasp_cli.ops.rotations import axis_angle_to_matrix, matrix_to_axis_angle

    b = len(global_orient)
    rot = np.broadcast_to(np.asarray(rot, np.float64), (b, 3, 3))
    shift = np.broadcast_to(np.asarray(shift, np.float64), (b, 3))
    r_h = axis_angle_to_matrix(torch.as_tensor(np.asarray(global_orient, np.float64))).numpy()
    go = matrix_to_axis_angle(torch.as_tensor(rot @ r_h)).numpy()
    j0 = wrist_rest(model, betas)
    tr = np.einsum("bij,bj->bi", rot, j0 + np.asarray(transl, np.float64)) + shift - j0
    return go, tr


def fit_rigid(model, hand_pose, betas, target: np.ndarray):
    """Global orientation and translation that put the hand (pose, shape given) on `target`
    (B, V, 3) vertices: a batched Kabsch fit. Returns (global_orient, transl, mean error m)."""
    b = len(hand_pose)
    zeros = np.zeros((b, 3))
    canon = pose_hands(model, zeros, hand_pose, betas, zeros)  # (B, V, 3)
    cm, tm = canon.mean(1, keepdims=True), target.mean(1, keepdims=True)
    h = np.einsum("bvi,bvj->bij", canon - cm, target - tm)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("bij,bjk->bik", u, vt).transpose(0, 2, 1)))
    fix = np.tile(np.eye(3), (b, 1, 1))
    fix[:, 2, 2] = d
    rot = np.einsum("bji,bjk,bkl->bil", vt, fix, u.transpose(0, 2, 1))  # V S U^T
    shift = tm[:, 0] - np.einsum("bij,bj->bi", rot, cm[:, 0])
    go, tr = change_frame(model, zeros, betas, zeros, rot, shift)
    err = np.linalg.norm(pose_hands(model, go, hand_pose, betas, tr) - target, axis=-1).mean(1)
    return go, tr, err


def _surface_distance(mesh, points: np.ndarray):
    """(P, 3) -> signed distance (P,) (negative inside, by the closest face's normal) and the
    closest surface points (P, 3)."""
    import trimesh

    closest, dist, tri = trimesh.proximity.closest_point(mesh, points)
    side = np.einsum("pi,pi->p", points - closest, mesh.face_normals[tri])
    return np.where(side < 0, -dist, dist), closest


@dataclass(frozen=True)
class ImportReport:
    folder: Path
    read: int  # grasps the source gave
    kept: int  # of which in thumb contact and written
    objects: int
    reused: bool  # an earlier import was found in the cache


def import_grasps(
    grasps: HandInObject,
    meshes: Callable[[str], "object"],
    asset,
    out: Path,
    *,
    num_points: int,
    region_size: int,
    seed: int = 0,
    made: dict | None = None,
) -> tuple[Path, int]:
    """Write the grasps in thumb contact as a grasp dataset at `out` (atomically); returns
    (out, grasps kept). meshes(object_id) -> trimesh.Trimesh in the object frame, metres."""
    from regiongrasp_cli.dataset.format import write_grasp_dataset
    from regiongrasp_cli.points.sample import sample_surface

    model = _model(asset)
    pulp = np.asarray(asset.vertex_sets["thumb_pulp"], np.int64)
    ids = np.asarray(grasps.object_id)
    keep_rows, centres, sds = [], [], []
    clouds = {}
    for oid in sorted(set(ids.tolist())):
        rows = np.flatnonzero(ids == oid)
        mesh = meshes(oid)
        cloud = sample_surface(mesh, num_points=num_points, seed=seed)
        verts = pose_hands(model, grasps.global_orient[rows], grasps.hand_pose[rows], grasps.betas[rows],
                           grasps.transl[rows], vertex_ids=pulp)  # (b, P, 3)
        sd, closest = _surface_distance(mesh, verts.reshape(-1, 3))
        sd, closest = sd.reshape(len(rows), -1), closest.reshape(len(rows), -1, 3)
        inside = (sd >= CONTACT_WINDOW_M[0]) & (sd <= CONTACT_WINDOW_M[1])
        took = False
        for r, row in enumerate(rows):
            if not inside[r].any():
                continue
            k = int(np.argmin(np.where(inside[r], np.abs(sd[r]), np.inf)))
            nearest = int(np.argmin(np.linalg.norm(cloud.points - closest[r, k], axis=1)))
            keep_rows.append(row)
            centres.append(cloud.points[nearest])
            sds.append(sd[r, k])
            took = True
        if took:
            clouds[oid] = (cloud.points, cloud.normals)
    keep = np.asarray(keep_rows, np.int64)
    if len(keep) == 0:
        raise InputError("no grasp of the dataset has the thumb pulp on the object (within 2 mm inside .. 5 mm outside)")
    arrays = {
        "object_id": ids[keep].astype(str),
        "global_orient": grasps.global_orient[keep], "hand_pose": grasps.hand_pose[keep],
        "betas": grasps.betas[keep], "transl": grasps.transl[keep],
        "region_center": np.asarray(centres, np.float32), "region_size": np.full(len(keep), region_size, np.int64),
        "q_thumb_sd_mm": np.asarray(sds, np.float32) * 1000.0, "q_fit_mm": grasps.fit_error_mm[keep].astype(np.float32),
    }
    quality = {"thumb_sd_mm": "signed distance of the thumb-pulp vertex nearest the surface (mm, negative inside)",
               "fit_mm": "mean hand-vertex error of the imported parameters against the source's hand (mm)"}
    write_grasp_dataset(out, arrays, hand_id=asset.hand_id, made=dict(made or {}), quality=quality,
                        object_clouds=clouds)
    return out, len(keep)


def source_key(files: Iterable[Path], **settings) -> str:
    """A key over the source files (name, size, mtime) and the import settings."""
    h = hashlib.sha256(json.dumps({"v": IMPORT_VERSION, **settings}, sort_keys=True, default=str).encode())
    for f in files:
        st = f.stat()
        h.update(f"{f}|{st.st_size}|{st.st_mtime_ns}\n".encode())
    return h.hexdigest()[:16]


def cached_import(name: str, key: str, build: Callable[[Path], tuple[Path, int]], read: int) -> ImportReport:
    """The cached import `name-key` under `resources.cache_dir()/datasets/`, built when missing."""
    from regiongrasp_cli.dataset.format import read_grasp_dataset
    from regiongrasp_cli.resources import cache_dir

    out = cache_dir() / "datasets" / f"{name}-{key}"
    if (out / "manifest.json").is_file():
        try:
            data = read_grasp_dataset(out)
            return ImportReport(out, read, data.num_grasps, len(set(data.arrays["object_id"].tolist())), True)
        except InputError:
            import shutil

            shutil.rmtree(out, ignore_errors=True)  # a damaged import is made again
    out, kept = build(out)
    data = read_grasp_dataset(out)
    return ImportReport(out, read, kept, len(set(data.arrays["object_id"].tolist())), False)
