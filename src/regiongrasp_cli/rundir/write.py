"""Write a run folder (`rundir.content.RunContent`), all at once or not at all.

Layout (in the input mesh's frame; meshes in its units, hand parameters in metres; positions
float32, or float64 for a mesh far from its origin for its size, `outputs.far_from_origin`):

    grasps.json       tool version, command, seed, mesh path + sha256, units, hand model,
                      the region, and per grasp its parameters and metrics
    grasps.npz        the same arrays stacked (K, ...) plus vertices, faces, object points;
                      with --refine also before_refine_{vertices,global_orient,hand_pose,transl}
                      (the sampled hands); with --top-k also sample_index and score (K,);
                      MANO fitted to open-hand grasps: mano_fit_{joint,surface}_error_mm (K,)
    hands/grasp_000.obj ...   one hand mesh per grasp, vertex order of the hand model
    object.obj        the mesh used;  region.ply  the resampled cloud, region coloured
    scene.glb         object (region coloured) and every grasp as a named node

Everything is written into a temporary sibling folder that is renamed into place at the end,
so a crash or a concurrent run never leaves a half-written folder (outputs.atomic_folder). Two
runs racing for the same new folder: the first rename wins, the other fails with one line.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Callable

import numpy as np

from regiongrasp_cli.colors import ANCHOR_RGB8, HAND_RGB8, OBJECT_RGB8, REGION_RGB8
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.mesh.obj import face_rows, obj_text
from regiongrasp_cli.outputs import atomic_folder, point_cloud_ply, position_dtype, scene_glb
from regiongrasp_cli.rundir.content import RunContent
from regiongrasp_cli.rundir.format import (BEFORE_REFINE, FORMAT, GRASPS_JSON, GRASPS_NPZ, HANDS, OBJECT_OBJ, RUN_FILES,
                                           REGION_PLY, SCENE_GLB, hand_name)



def is_run_folder(path: str | Path) -> bool:
    """Whether `path` is a folder this tool wrote: its grasps.json names FORMAT (the marker)."""
    doc = Path(path) / GRASPS_JSON
    try:
        if not doc.is_file() or doc.is_symlink():
            return False
        with doc.open("rb") as f:
            head = f.read(256).decode("utf-8", errors="replace")
        return f'"format": "{FORMAT}"' in head
    except (OSError, UnicodeDecodeError):
        return False


def foreign_entry(path: Path) -> Path | None:
    """The first entry of run folder `path` that this tool does not write (`RUN_FILES`; a
    user's notes file or input mesh, say), looking into hands/ too; None if there is none."""
    for entry in sorted(path.iterdir()):
        if entry.name not in RUN_FILES:
            return entry
        if entry.name == HANDS and entry.is_dir() and not entry.is_symlink():
            for hand in sorted(entry.iterdir()):
                if not (hand.name.startswith("grasp_") and hand.suffix == ".obj"):
                    return hand
    return None


def check_output_dir(path: str | Path, overwrite: bool, *, holds_runs: bool = False) -> Path:
    """Refuse, before any work, an output folder that exists (without overwrite) or can't be made.

    With overwrite, a non-empty folder is replaced only if it is a previous run folder
    (`is_run_folder`) holding nothing but what this tool writes (`RUN_FILES`): anything else of
    the user's is never deleted. holds_runs: the folder is a batch's root, which holds run
    folders and is itself never replaced."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {path} exists and is not a folder")
    if path.exists() and not holds_runs and any(path.iterdir()):
        if not overwrite:
            raise InputError(f"--out {path} already exists and is not empty; pass --overwrite to replace it")
        if not is_run_folder(path):
            raise InputError(f"--out {path} is not a regiongrasp run folder (no {GRASPS_JSON} of {FORMAT}); "
                             "--overwrite replaces only those, so remove or rename it yourself")
        other = foreign_entry(path)
        if other is not None:
            raise InputError(f"--out {path} holds {other.relative_to(path)}, which regiongrasp did not write; "
                             "--overwrite would delete it, so move it out first")
    parent = path.resolve().parent
    if not parent.is_dir():
        raise InputError(f"--out parent folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(f"--out parent folder {parent} is not writable")
    return path


def _region_colors(grasps: RunContent) -> np.ndarray:
    n = len(grasps.obj.sample.points)
    colors = np.tile(np.array(OBJECT_RGB8, dtype=np.uint8), (n, 1))
    colors[grasps.region.point_ids] = REGION_RGB8
    colors[grasps.region.anchor_index] = ANCHOR_RGB8
    return colors


def _mesh_vertex_colors(grasps: RunContent) -> np.ndarray:
    """Colour each object vertex like its nearest resampled point (region or not)."""
    from scipy.spatial import cKDTree

    sample_colors = _region_colors(grasps)
    _, nearest = cKDTree(grasps.obj.sample.points).query(grasps.obj.mesh.vertices_m)
    rgba = np.full((len(nearest), 4), 255, dtype=np.uint8)
    rgba[:, :3] = sample_colors[nearest]
    return rgba


def _json_doc(grasps: RunContent) -> dict:
    obj, region, hands = grasps.obj, grasps.region, grasps.hands
    scale = obj.mesh.scale
    transl = hands.transl
    return {
        "format": FORMAT,
        **grasps.meta,
        "mesh": {"path": str(obj.mesh.path), "sha256": obj.mesh.sha256, "units": obj.mesh.units,
                 "is_point_cloud": obj.mesh.is_point_cloud},
        "frames": {
            "meshes": f"input mesh frame, {obj.mesh.units}",
            "hand_parameters": "input mesh frame, metres (mesh coordinates x unit scale)",
            "model_frame_offset_m": obj.frame.offset.round(9).tolist(),
        },
        "hand": {
            "id": grasps.hand_id,
            "num_vertices": int(hands.vertices.shape[1]),
            "thumb_pulp_vertex_ids": np.asarray(grasps.vertex_sets.get("thumb_pulp", []), dtype=int).tolist(),
            "parameters": "MANO layout: global_orient (3) and hand_pose (45) axis-angle, betas (10), transl (3)",
        },
        "region": {
            "center": (region.center / scale).round(9).tolist(),
            "requested_center": (region.requested / scale).round(9).tolist(),
            "center_point_id": int(region.anchor_index),
            "size": int(len(region.patch_ids)),
            "patch_ids": region.patch_ids.tolist(),
            "point_ids": region.point_ids.tolist(),
            "num_points": int(len(obj.sample.points)),
            "points_within_m": obj.within_m,
        },
        "grasps": [
            {
                "index": i,
                "mesh": f"{HANDS}/{hand_name(i)}.obj",
                "global_orient": hands.global_orient[i].round(7).tolist(),
                "hand_pose": hands.hand_pose[i].round(7).tolist(),
                "betas": hands.betas[i].round(7).tolist(),
                "transl": transl[i].round(9).tolist(),
                **(grasps.ranking[i] if grasps.ranking else {}),
                **({"mano_fit": grasps.mano_fit[i]} if grasps.mano_fit else {}),
                "metrics": grasps.metrics[i] if grasps.metrics else {},
            }
            for i in range(len(grasps))
        ],
    }


def _write_all(grasps: RunContent, folder: Path) -> None:
    obj = grasps.obj
    hands_file = grasps.hands.vertices  # (K, V, 3) file units
    (folder / HANDS).mkdir()
    hand_faces = face_rows(grasps.faces)  # the same for every hand: formatted once
    for i, verts in enumerate(hands_file):
        (folder / HANDS / f"{hand_name(i)}.obj").write_text(obj_text(verts, grasps.faces, hand_name(i), hand_faces))
    points_file = obj.sample.points / obj.mesh.scale
    (folder / REGION_PLY).write_bytes(point_cloud_ply(points_file, obj.sample.normals, _region_colors(grasps)))
    if obj.mesh.is_point_cloud:
        object_rgba = np.full((len(obj.mesh.vertices), 4), 255, dtype=np.uint8)
        object_rgba[:, :3] = OBJECT_RGB8
        parts = [("object", obj.mesh.vertices, None, object_rgba)]
    else:
        (folder / OBJECT_OBJ).write_text(obj_text(obj.mesh.vertices, obj.mesh.faces, "object"))
        parts = [("object", obj.mesh.vertices, obj.mesh.faces, _mesh_vertex_colors(grasps))]
    hand_rgba = np.tile(np.array([*HAND_RGB8, 255], dtype=np.uint8), (hands_file.shape[1], 1))
    parts += [(hand_name(i), verts, grasps.faces, hand_rgba) for i, verts in enumerate(hands_file)]
    (folder / SCENE_GLB).write_bytes(scene_glb(parts))

    np.savez_compressed(folder / GRASPS_NPZ, **_arrays(grasps))
    (folder / GRASPS_JSON).write_text(json.dumps(_json_doc(grasps), indent=1) + "\n")


def write_measurable(grasps: RunContent, folder: str | Path) -> Path:
    """Only what `rundir.read.load_run` reads (grasps.npz, object.obj, grasps.json) into an
    existing empty folder: `--top-k` measures all N samples this way before choosing."""
    folder = Path(folder)
    obj = grasps.obj
    if not obj.mesh.is_point_cloud:
        (folder / OBJECT_OBJ).write_text(obj_text(obj.mesh.vertices, obj.mesh.faces, "object"))
    np.savez(folder / GRASPS_NPZ, **_arrays(grasps))
    (folder / GRASPS_JSON).write_text(json.dumps(_json_doc(grasps), indent=1) + "\n")
    return folder


def _arrays(grasps: RunContent) -> dict[str, np.ndarray]:
    """The grasps.npz arrays (input mesh frame; see the module doc)."""
    obj, hands = grasps.obj, grasps.hands
    points_file = obj.sample.points / obj.mesh.scale
    position = position_dtype(obj.mesh.vertices)  # one dtype for every position of the run
    arrays = {
        "global_orient": hands.global_orient.astype(np.float32),
        "hand_pose": hands.hand_pose.astype(np.float32),
        "betas": hands.betas.astype(np.float32),
        "transl": hands.transl.astype(position),
        "vertices": hands.vertices.astype(position),
        "faces": grasps.faces.astype(np.int64),
        "sealed_faces": grasps.sealed_faces.astype(np.int64),
        "object_points": points_file.astype(position),
        "object_normals": obj.sample.normals.astype(np.float32),
        "region_point_ids": grasps.region.point_ids.astype(np.int64),
        "region_patch_ids": grasps.region.patch_ids.astype(np.int64),
        "region_center": (grasps.region.center / obj.mesh.scale).astype(np.float64),
        "unit_scale": np.float64(obj.mesh.scale),
        **{f"vs_{name}": np.asarray(ids, dtype=np.int64) for name, ids in grasps.vertex_sets.items()},
    }
    if grasps.before_refine is not None:  # the sampled hands, for the before/after metrics
        before = grasps.before_refine
        arrays.update({
            f"{BEFORE_REFINE}_global_orient": before.global_orient.astype(np.float32),
            f"{BEFORE_REFINE}_hand_pose": before.hand_pose.astype(np.float32),
            f"{BEFORE_REFINE}_transl": before.transl.astype(position),
            f"{BEFORE_REFINE}_vertices": before.vertices.astype(position),
        })
    if grasps.ranking:
        arrays["sample_index"] = np.array([r["sample_index"] for r in grasps.ranking], dtype=np.int64)
        arrays["score"] = np.array([r["score"] for r in grasps.ranking], dtype=np.float64)
    for key in ("joint_error_mm", "surface_error_mm") if grasps.mano_fit else ():
        arrays[f"mano_fit_{key}"] = np.array([r[key] for r in grasps.mano_fit], dtype=np.float64)
    return arrays


def write_run(grasps: RunContent, out_dir: str | Path, overwrite: bool = False,
              finalize: Callable[[Path], None] | None = None) -> Path:
    """Write every output file of `grasps` into `out_dir`, atomically (see the module doc).

    `finalize(folder)` runs on the complete temporary folder before it is published (the
    metrics report is written there)."""
    out_dir = check_output_dir(out_dir, overwrite)
    with atomic_folder(out_dir, overwrite=overwrite) as tmp:
        _write_all(grasps, tmp)
        if finalize is not None:
            finalize(tmp)
    return out_dir
