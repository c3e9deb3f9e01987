"""The in-memory training view of a grasp dataset ("regiongrasp-grasps/1", whose reader and
writer live in `dataset.format`): objects resampled and grouped once, region masks per grasp.

Training works in the object-centred frame: the mean of the object's N points is subtracted
from the object, the region centre and the hand translation.

Shapes: M grasps, N object points, G patches, S patch size, K objects.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.dataset.format import GraspArrays, read_grasp_dataset
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import check_npz
from regiongrasp_cli.outputs import save_cache_npz

# region_fn(points (N,3), normals (N,3), center_idx (G,), patch_idx (G,S), region_center (3,), R)
#   -> patch ids (R,) of the condition region
RegionFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int], np.ndarray]
# object_loader(object_id) -> (points (N,3), normals (N,3)) already resampled to N points
ObjectLoader = Callable[[str], tuple[np.ndarray, np.ndarray]]


def object_clouds_loader(root: str | os.PathLike, manifest: dict, num_points: int, seed: int = 0) -> ObjectLoader:
    """How to get each object's (N, 3) points and normals: from `object_clouds.npz` when the
    dataset has it, else by resampling the meshes the manifest lists with the lead's
    `points.sample.sample_surface`."""
    root = Path(root)
    if manifest.get("object_clouds"):
        path = root / manifest["object_clouds"]
        if not path.is_file():
            raise InputError(f"{root}: object clouds file {path.name} is missing")
        check_npz(path)
        clouds = np.load(path, allow_pickle=False)

        def from_npz(oid: str) -> tuple[np.ndarray, np.ndarray]:
            key = f"{oid}/points"
            if key not in clouds.files:
                raise InputError(f"{path}: no cloud for object {oid!r}")
            pts, nrm = clouds[key], clouds[f"{oid}/normals"]
            if len(pts) != num_points:
                raise InputError(f"{path}: object {oid!r} has {len(pts)} points, the model needs {num_points}")
            return pts.astype(np.float32), nrm.astype(np.float32)

        return from_npz
    meshes = manifest.get("objects") or {}

    def from_mesh(oid: str) -> tuple[np.ndarray, np.ndarray]:
        import trimesh

        from regiongrasp_cli.points.sample import sample_surface

        if oid in meshes:
            mesh = trimesh.load(root / meshes[oid], force="mesh")
        else:  # an object library id (the synthesiser's datasets): the library's own mesh
            from regiongrasp_cli.objects.library import load_mesh as load_library_mesh

            try:
                mesh = load_library_mesh(oid)
            except InputError:
                raise InputError(f"{root}: no geometry for object {oid!r} (not in the manifest, not a library id)") from None
        s = sample_surface(mesh, num_points=num_points, seed=seed)
        return s.points.astype(np.float32), s.normals  # as object_clouds.npz gives them

    return from_mesh


def default_region_fn(points, normals, center_idx, patch_idx, region_center, region_size) -> np.ndarray:
    """Region patches as `generate` chooses them: the lead's surface-distance selection."""
    from regiongrasp_cli.points.region import nearest_point, region_patch_ids

    anchor, _ = nearest_point(points, np.asarray(region_center, np.float64))
    return region_patch_ids(points, normals, center_idx, anchor, region_size)


@dataclass(frozen=True)
class ObjectTable:
    """Per-object tensors, object-centred. K objects, indices match `ids`."""

    ids: list[str]
    points: "torch.Tensor"  # (K, N, 3)
    normals: "torch.Tensor"  # (K, N, 3)
    centroid: "torch.Tensor"  # (K, 3) mean of the raw points, subtracted everywhere
    centers: "torch.Tensor"  # (K, G, 3)
    center_idx: "torch.Tensor"  # (K, G)
    patch_idx: "torch.Tensor"  # (K, G, S)
    neighborhoods: "torch.Tensor"  # (K, G, S, 3)


@dataclass(frozen=True)
class TrainingSet:
    """Grasps ready for batching: one row per grasp, objects by index into `objects`."""

    objects: ObjectTable
    object_index: "torch.Tensor"  # (M,) long
    global_orient: "torch.Tensor"  # (M, 3)
    hand_pose: "torch.Tensor"  # (M, 45)
    betas: "torch.Tensor"  # (M, 10)
    transl: "torch.Tensor"  # (M, 3) object-centred
    region_mask: "torch.Tensor"  # (M, G) bool
    region_points: "torch.Tensor"  # (M, N) bool: the region's points (as `points.region` picks them)
    hand_id: str
    dataset_hash: str

    def __len__(self) -> int:
        return len(self.object_index)

    def subset(self, rows: "torch.Tensor") -> "TrainingSet":
        import dataclasses

        fields = ("object_index", "global_orient", "hand_pose", "betas", "transl", "region_mask", "region_points")
        return dataclasses.replace(self, **{f: getattr(self, f)[rows] for f in fields})

    def batch(self, rows: "torch.Tensor") -> dict:
        """The tensors of grasps `rows` (B,), objects gathered per row."""
        o = self.object_index[rows]
        t = self.objects
        return {
            "obj_points": t.points[o], "obj_normals": t.normals[o], "neighborhoods": t.neighborhoods[o],
            "centers": t.centers[o],
            "object_index": o, "region_mask": self.region_mask[rows], "region_points": self.region_points[rows],
            "global_orient": self.global_orient[rows], "hand_pose": self.hand_pose[rows],
            "betas": self.betas[rows], "transl": self.transl[rows],
        }


def build_objects(ids: list[str], loader: ObjectLoader, num_patches: int, patch_size: int) -> ObjectTable:
    import torch

    from regiongrasp_cli.points.patches import group_patches

    pts, nrm = zip(*(loader(oid) for oid in ids))
    points = torch.as_tensor(np.stack(pts), dtype=torch.float32)
    normals = torch.as_tensor(np.stack(nrm), dtype=torch.float32)
    centroid = points.mean(dim=1)
    points = points - centroid[:, None]
    chunks = [group_patches(points[i : i + 64], num_patches, patch_size) for i in range(0, len(ids), 64)]
    cat = lambda name: torch.cat([getattr(c, name) for c in chunks])  # noqa: E731
    return ObjectTable(list(ids), points, normals, centroid, cat("centers"), cat("center_idx"), cat("idx"), cat("neighborhoods"))


def build_training_set(
    data: GraspArrays,
    objects: ObjectTable,
    region_size: int,
    region_fn: RegionFn = default_region_fn,
    cache_key: str | None = None,
) -> TrainingSet:
    """Region masks from each grasp's `region_center` on its object's patches; hand
    translation moved into the object-centred frame.

    The surface-distance region selection costs ~17 ms a grasp (6 min for 20 000), so with a
    `cache_key` the masks are kept in the user cache (`resources.cache_dir()/regions/`)."""
    import torch

    from regiongrasp_cli.points.region import nearest_centers

    a = data.arrays
    lookup = {oid: i for i, oid in enumerate(objects.ids)}
    unknown = sorted(set(a["object_id"].tolist()) - set(lookup))
    if unknown:
        raise InputError(f"grasps refer to objects without geometry: {', '.join(unknown[:5])}")
    obj_index = torch.as_tensor([lookup[o] for o in a["object_id"].tolist()], dtype=torch.long)
    m = len(obj_index)
    g = objects.centers.shape[1]
    n = objects.points.shape[1]
    region_mask = torch.zeros(m, g, dtype=torch.bool)
    region_points = torch.zeros(m, n, dtype=torch.bool)
    pts_np = objects.points.numpy()
    nrm_np = objects.normals.numpy()
    cidx_np = objects.center_idx.numpy()
    pidx_np = objects.patch_idx.numpy()
    centroid = objects.centroid.numpy()
    cached = _load_region_cache(cache_key, m, g, n)
    if cached is not None:
        region_mask, region_points = cached
    slots: dict[int, np.ndarray] = {}  # per object: each point's surface-nearest patch (G index)
    for i in range(m if cached is None else 0):
        k = int(obj_index[i])
        centre = a["region_center"][i] - centroid[k]  # into the object-centred frame
        ids = np.asarray(region_fn(pts_np[k], nrm_np[k], cidx_np[k], pidx_np[k], centre, region_size), np.int64)
        region_mask[i, torch.as_tensor(ids)] = True
        if k not in slots:
            slots[k] = nearest_centers(pts_np[k], nrm_np[k], cidx_np[k])
        # = points.region.region_point_ids(points, normals, center_idx, ids), once per object
        region_points[i, torch.as_tensor(np.flatnonzero(np.isin(slots[k], ids)))] = True
    if cached is None:
        _save_region_cache(cache_key, region_mask, region_points)
    f = lambda key: torch.as_tensor(a[key], dtype=torch.float32)  # noqa: E731
    transl = f("transl") - objects.centroid[obj_index]
    return TrainingSet(objects, obj_index, f("global_orient"), f("hand_pose"), f("betas"), transl,
                       region_mask, region_points, str(data.manifest.get("hand_id", "")), data.dataset_hash)


def _region_cache_path(key: str) -> Path:
    from regiongrasp_cli.resources import cache_dir

    return cache_dir() / "regions" / f"{key}.npz"


def _load_region_cache(key: str | None, m: int, g: int, n: int):
    import torch

    if key is None:
        return None
    path = _region_cache_path(key)
    if not path.is_file():
        return None
    try:
        check_npz(path)
        with np.load(path, allow_pickle=False) as f:
            mask, pts = f["region_mask"], f["region_points"]
    except (OSError, ValueError, KeyError, InputError):
        return None  # a damaged cache is rebuilt
    if mask.shape != (m, g) or pts.shape != (m, n):
        return None
    return torch.as_tensor(mask), torch.as_tensor(pts)


def _save_region_cache(key: str | None, mask, pts) -> None:
    if key is None:
        return
    # a read-only cache folder only costs time
    save_cache_npz(_region_cache_path(key), {"region_mask": mask.numpy(), "region_points": pts.numpy()},
                   compressed=False)


def split_by_object(ids: list[str], fraction: float, seed: int) -> tuple[set[str], set[str]]:
    """Deterministic train / validation split of object ids (validation objects unseen)."""
    unique = sorted(set(ids))
    if fraction <= 0.0 or len(unique) < 2:
        return set(unique), set()
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(unique))
    n_val = max(1, int(round(fraction * len(unique))))
    val = {unique[i] for i in order[:n_val]}
    return set(unique) - val, val


def load_training_data(
    root: str | os.PathLike,
    *,
    num_points: int,
    num_patches: int,
    patch_size: int,
    region_size: int,
    object_seed: int = 0,
    region_fn: RegionFn = default_region_fn,
    object_loader: ObjectLoader | None = None,
) -> TrainingSet:
    """Read a dataset folder into a TrainingSet (objects resampled and grouped once)."""
    data = read_grasp_dataset(root)
    loader = object_loader or object_clouds_loader(root, data.manifest, num_points, object_seed)
    ids = sorted(set(data.arrays["object_id"].tolist()))
    objects = build_objects(ids, loader, num_patches, patch_size)
    key = None
    if region_fn is default_region_fn:  # only the shared rule is cached (tests pass their own)
        import regiongrasp_cli.points.region as region_module

        # the region rule's own source is part of the key: a change to it invalidates the cache
        rule = hashlib.sha256(Path(region_module.__file__).read_bytes()).hexdigest()[:12]
        text = f"{data.dataset_hash}|{num_points}|{num_patches}|{patch_size}|{region_size}|{object_seed}|{rule}"
        key = hashlib.sha256(text.encode()).hexdigest()[:20]
    return build_training_set(data, objects, region_size, region_fn, key)
