"""Posing a hand from a named pose or a parameters file, and writing it as an OBJ mesh."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.outputs import atomic_write_text

FLOAT32_MAX = float(np.finfo(np.float32).max)
PARAM_SIZES = {"global_orient": 3, "hand_pose": 45, "betas": None, "transl": 3}


def read_params(path: str | os.PathLike, num_betas: int) -> dict[str, np.ndarray]:
    """A parameters JSON -> arrays: an object with any of global_orient (3), hand_pose (45),
    betas (<= num_betas) and transl (3), each a list of finite numbers (axis-angle, metres)."""
    from regiongrasp_cli.inputs import regular_file_size

    path = Path(path)
    regular_file_size(path, "parameters")
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"parameters file not found: {path}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read parameters file {path}: {exc}") from None
    except RecursionError:
        raise InputError(f"parameters file {path} is nested too deeply") from None
    if not isinstance(data, dict):
        raise InputError(f"parameters file {path} must hold a JSON object")
    unknown = sorted(set(data) - set(PARAM_SIZES))
    if unknown:
        raise InputError(f"parameters file {path}: unknown keys {', '.join(unknown)} (allowed: {', '.join(PARAM_SIZES)})")
    out = {}
    for key, value in data.items():
        size = PARAM_SIZES[key] if key != "betas" else None
        if not isinstance(value, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            raise InputError(f"parameters file {path}: {key} must be a list of numbers")
        if not all(math.isfinite(x) and abs(x) <= FLOAT32_MAX for x in value):  # they are posed in float32
            raise InputError(f"parameters file {path}: {key} must be finite numbers of at most {FLOAT32_MAX:.3g}")
        if size is not None and len(value) != size:
            raise InputError(f"parameters file {path}: {key} needs {size} numbers, got {len(value)}")
        if key == "betas" and not 0 < len(value) <= num_betas:
            raise InputError(f"parameters file {path}: betas needs 1 to {num_betas} numbers, got {len(value)}")
        out[key] = np.asarray(value, dtype=np.float32)
    return out


def posed_vertices(asset, params: dict[str, np.ndarray]) -> np.ndarray:
    """(V, 3) vertices of one hand posed by a params dict (keys as in PARAM_SIZES)."""
    import torch

    from regiongrasp_cli.hand.model import HandModel

    model = HandModel(asset)
    tensors = {k: torch.as_tensor(v)[None] for k, v in params.items()}
    with torch.no_grad():
        return model(**tensors).vertices[0].numpy()


def write_obj(path: str | os.PathLike, vertices: np.ndarray, faces: np.ndarray, header: str = "") -> Path:
    """Write an OBJ atomically (temp file in the same folder, then rename)."""
    path = Path(path)
    if path.suffix.lower() != ".obj":
        raise InputError(f"the export file must end in .obj, got {path.name}")
    if not path.parent.is_dir():
        raise InputError(f"the export folder does not exist: {path.parent}")
    if not np.isfinite(vertices).all():
        raise InputError(f"the posed hand has non-finite vertices (angles or translations too large?); {path.name} not written")
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def export_hand(asset, out: str | os.PathLike, pose: str | None = None, params_file: str | os.PathLike | None = None,
                sealed: bool = False) -> dict:
    """Pose the hand (a named pose, or a parameters file) and write it to `out` (.obj).
    Returns facts about what was written."""
    from regiongrasp_cli.hand.poses import named_pose

    if pose is not None and params_file is not None:
        raise InputError("give either --pose or --params, not both")
    if params_file is not None:
        params = read_params(params_file, asset.num_betas)
        what = f"params {Path(params_file).name}"
    else:
        name = pose or "rest"
        go, hp = named_pose(asset, name)
        params = {"global_orient": go, "hand_pose": hp}
        what = f"pose {name}"
    vertices = posed_vertices(asset, params)
    faces = asset.sealed_faces if sealed else asset.faces
    path = write_obj(out, vertices, faces, header=f"regiongrasp hand {asset.hand_id}, {what}, metres")
    return {"path": str(path), "hand_id": asset.hand_id, "posed_from": what, "vertices": int(len(vertices)),
            "faces": int(len(faces)), "sealed": bool(sealed)}
