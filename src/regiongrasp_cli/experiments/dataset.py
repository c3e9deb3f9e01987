"""A grasp dataset ("regiongrasp-grasps/1", made by `regiongrasp synth`) as metrics input.

The dataset stores hand parameters per grasp (object frame, metres) and the object by its
library id. To measure it like a `generate` output, each group of grasps that share an
object and a region becomes one run folder (grasps.npz, object.obj, grasps.json, ...): the
object is the library's cached, repaired mesh (`objects.cache.object_geometry`, the mesh the
synthesiser used), resampled by `points.prepare.prepare_object` with seed 0 (so the region
anchors of the dataset index the same 2048 points), the region is re-selected at the
grasp's `region_center` with its `region_size`, and the hand vertices come from the hand
layer. A manifest that lists its own meshes (`"objects": {id: path}`) is read from those.

Shapes: M grasps of the dataset, K grasps of one group, V hand vertices, N object points.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from regiongrasp_cli.dataset.format import FORMAT as DATASET_FORMAT
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.inputs import read_json


def is_grasp_dataset(path: str | Path) -> bool:
    """True when `path` is a folder with a manifest.json of format "regiongrasp-grasps/1"; a
    manifest.json that is not readable JSON, or nested too deeply, is an InputError naming it
    (`inputs.read_json`)."""
    manifest = Path(path) / "manifest.json"
    if not manifest.is_file():
        return False
    doc = read_json(manifest)
    return isinstance(doc, dict) and doc.get("format") == DATASET_FORMAT


def library_object(object_id: str, *, num_points: int = 2048, num_patches: int = 128, patch_size: int = 32,
                   mesh_path: str | Path | None = None):
    """A library object (or a mesh file, when `mesh_path` is given) as a prepared
    `points.prepare.ObjectInput`: the cached repaired mesh in metres, its own frame, resampled
    with seed 0 (the synthesiser's and training's sample)."""
    from regiongrasp_cli.mesh.load import LoadedMesh, load_mesh
    from regiongrasp_cli.points.prepare import prepare_object

    if mesh_path is not None:
        loaded = load_mesh(Path(mesh_path))
    else:
        from regiongrasp_cli.objects.cache import object_geometry

        mesh = object_geometry(object_id).mesh
        loaded = LoadedMesh(path=Path(f"{object_id}.obj"), sha256="", vertices=np.asarray(mesh.vertices, np.float64),
                            faces=np.asarray(mesh.faces, np.int64), units="m", scale=1.0)
    return prepare_object(loaded, num_points=num_points, seed=0, num_patches=num_patches, patch_size=patch_size)


@dataclass(frozen=True)
class DatasetGroup:
    """Rows (indices into the dataset's M grasps) sharing one object and one region."""

    object_id: str
    region_key: int
    rows: np.ndarray

    @property
    def name(self) -> str:
        return f"{self.object_id}_a{self.region_key:04d}"


def region_groups(arrays: dict, object_ids: Sequence[str] | None = None) -> list[DatasetGroup]:
    """Group the dataset's grasps by object and region, in dataset order of first appearance.

    The region is `region_anchor` when the dataset has it, else the rounded `region_center`
    (numbered in order of appearance). `object_ids` keeps only those objects.
    """
    oids = np.asarray(arrays["object_id"]).astype(str)
    if "region_anchor" in arrays:
        keys = np.asarray(arrays["region_anchor"], dtype=np.int64)
    else:
        centres = [tuple(np.round(c, 6)) for c in np.asarray(arrays["region_center"], np.float64)]
        numbers: dict = {}
        keys = np.array([numbers.setdefault((o, c), len(numbers)) for o, c in zip(oids, centres)], dtype=np.int64)
    wanted = None if object_ids is None else set(object_ids)
    groups: dict[tuple[str, int], list[int]] = {}
    for i, (oid, key) in enumerate(zip(oids, keys)):
        if wanted is None or oid in wanted:
            groups.setdefault((oid, int(key)), []).append(i)
    return [DatasetGroup(oid, key, np.array(rows, dtype=np.int64)) for (oid, key), rows in groups.items()]


def dataset_grasp_set(obj, arrays: dict, group: DatasetGroup, hand_model, asset, source: str):
    """The K grasps of one group as a `grasps.result.GraspSet` in the model frame."""
    import torch

    from regiongrasp_cli.grasps.result import GraspSet
    from regiongrasp_cli.points.region import select_region

    rows = group.rows
    first = rows[0]
    region = select_region(obj, center=tuple(float(x) for x in arrays["region_center"][first]),
                           region_size=int(arrays["region_size"][first]))

    def t(key):
        return torch.as_tensor(np.asarray(arrays[key][rows]), dtype=torch.float32)

    offset = torch.as_tensor(obj.frame.offset, dtype=torch.float32)
    transl = t("transl") - offset  # object frame -> model frame (the layer adds transl last)
    nb = int(asset.num_betas)
    betas = t("betas")[:, :nb] if nb else None
    with torch.no_grad():
        out = hand_model(global_orient=t("global_orient"), hand_pose=t("hand_pose"), betas=betas, transl=transl)
    return GraspSet(
        obj=obj, region=region, hand_id=asset.hand_id,
        global_orient=np.asarray(arrays["global_orient"][rows], np.float32),
        hand_pose=np.asarray(arrays["hand_pose"][rows], np.float32),
        betas=np.asarray(arrays["betas"][rows], np.float32), transl=transl.numpy(),
        vertices=out.vertices.numpy(), faces=np.asarray(asset.faces), sealed_faces=np.asarray(asset.sealed_faces),
        vertex_sets={k: np.asarray(v) for k, v in asset.vertex_sets.items()},
        meta={"source": source, "dataset_rows": rows.tolist(), "object_id": group.object_id},
    )


def write_dataset_runs(
    dataset: str | Path,
    out_dir: str | Path,
    object_ids: Sequence[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write one run folder per (object, region) group of `dataset` under `out_dir` (an
    existing folder); return the folders, in dataset order. InputError for a folder that is
    not a dataset, for a hand other than the bundled open hand, and when no grasp is left."""
    from regiongrasp_cli.rundir.write import write_run
    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.dataset.format import read_grasp_dataset

    dataset = Path(dataset)
    data = read_grasp_dataset(dataset)
    arrays, manifest = data.arrays, data.manifest
    asset = load_hand("open")
    hand_id = manifest.get("hand_id", asset.hand_id)
    if hand_id != asset.hand_id:
        raise InputError(f"{dataset}: grasps are for hand {hand_id!r}; only the bundled {asset.hand_id!r} can be measured here")
    groups = region_groups(arrays, object_ids)
    if not groups:
        raise InputError(f"{dataset}: no grasps of the objects asked for")
    meshes = manifest.get("objects") or {}
    hand_model = HandModel(asset)
    folders = []
    objects: dict[str, object] = {}
    for group in groups:
        if group.object_id not in objects:
            path = dataset / meshes[group.object_id] if group.object_id in meshes else None
            try:
                objects[group.object_id] = library_object(group.object_id, mesh_path=path)
            except InputError as exc:
                raise InputError(f"{dataset}: object {group.object_id!r}: {exc}") from None
        grasps = dataset_grasp_set(objects[group.object_id], arrays, group, hand_model, asset,
                                   source=f"grasp dataset {dataset.name}")
        folders.append(write_run(grasps.run_content(), Path(out_dir) / group.name))
        if progress is not None:
            progress(group.name)
    return folders


def run_folders(paths: Sequence[str | Path], work_dir: str | Path) -> tuple[list[Path], dict[str, str]]:
    """`rundir.read.find_runs` over `paths`, where a grasp dataset among them is first written
    as run folders under `work_dir` (an existing, empty folder). Returns the run folders in
    the order given and, for the written ones, the name to show for each (str(folder) ->
    "<dataset>/<object>_a<region>")."""
    from regiongrasp_cli.rundir.read import find_runs

    folders: list[Path] = []
    shown: dict[str, str] = {}
    for n, p in enumerate(map(Path, paths)):
        if is_grasp_dataset(p):
            target = Path(work_dir) / f"{n:03d}"
            target.mkdir()
            for folder in write_dataset_runs(p, target):
                folders.append(folder)
                shown[str(folder)] = f"{p}/{folder.name}"
        else:
            folders.extend(find_runs([p]))
    return folders, shown
