"""Write viewer.html into an output folder: one self-contained page, no network at view time.

The page is our own small WebGL viewer (static/viewer.js, no third-party code) with the
folder's meshes inlined as base64 arrays: every position quantised to uint16 in one shared
box (a step of box/65535, under 10 micrometres for a 50 cm scene), the hands sharing one
face list, so a page of 20 open hands stays well under a megabyte.
"""

from __future__ import annotations

import base64
import json
import math
from importlib import resources
from pathlib import Path
from string import Template

import numpy as np

from regiongrasp_cli import colors
from regiongrasp_cli.view.scene import ViewScene, load_view_scene

VIEWER_FORMAT = "regiongrasp-viewer/1"
VIEWER_NAME = "viewer.html"


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


def quantise(points: np.ndarray, box_min: np.ndarray, step: np.ndarray) -> np.ndarray:
    """(M, 3) float -> (M, 3) little-endian uint16 cells of the box (box_min, step per axis)."""
    q = np.rint((np.asarray(points, dtype=np.float64) - box_min) / step)
    return np.clip(q, 0, 65535).astype("<u2")


def _indices(faces: np.ndarray) -> tuple[str, str]:
    faces = np.asarray(faces, dtype=np.int64)
    if faces.size == 0 or faces.max() < 65536:
        return _b64(faces.astype("<u2")), "u16"
    return _b64(faces.astype("<u4")), "u32"


def _clean(value):
    """JSON-safe copy: non-finite floats become None (JSON has no NaN), numpy scalars plain."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _info_rows(scene: ViewScene) -> list[list]:
    doc = scene.doc
    mesh = doc.get("mesh", {})
    region = doc.get("region", {})
    decimals = max(0, math.ceil(-math.log10(1e-4 / scene.unit_scale)))  # 0.1 mm steps
    rows = [
        ["mesh", Path(str(mesh.get("path", "?"))).name],
        ["units", scene.units],
        ["hand", doc.get("hand", {}).get("id", "?")],
        ["region", f"{region.get('size', '?')} patches, {len(scene.region_ids)} of {len(scene.points)} points"],
        ["centre", ", ".join(f"{c:.{decimals}f}" for c in scene.anchor)],
    ]
    for key in ("version", "seed", "command"):
        if key in doc:
            rows.append([key, doc[key]])
    report = doc.get("metrics_report") or {}
    missing = set(report.get("left_out") or ())
    if missing:  # a quick report: say what the grasps' metrics lack and how to add it
        names = [name for key, name in (("contact_area_cm2", "contact"), ("depth_cm", "depth"), ("iv_cm3", "IV"),
                                        ("gd_cm", "GD"), ("force_closure", "force closure"),
                                        ("grip_success", "grip test")) if key in missing]
        lacking = ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else (names[0] if names else "some values")
        more = f"; {report['command']} adds them" if report.get("command") else ""
        rows.append(["metrics", f"{report.get('tier', 'partial')} report, no {lacking}{more}"])
    return rows


def viewer_payload(scene: ViewScene) -> dict:
    """Everything the page draws, as a JSON-ready dict (meshes as base64 arrays)."""
    from regiongrasp_cli.view.render import region_camera

    lo, hi = scene.bounds()
    step = np.maximum(hi - lo, 1e-9) / 65535.0
    box = {"min": lo.tolist(), "step": step.tolist()}
    index_types = []

    def mesh(vertices, faces):
        idx, kind = _indices(faces)
        index_types.append(kind)
        return {"positions": _b64(quantise(vertices, lo, step)), "indices": idx, "indexType": kind,
                "numFaces": int(len(faces))}

    obj = patch = None
    if scene.object_vertices is not None:
        obj = mesh(scene.object_vertices, scene.object_faces)
        if len(scene.patch_faces):
            patch = mesh(scene.patch_vertices, scene.patch_faces)
            patch["weight"] = _b64(np.rint(np.clip(scene.patch_weight, 0, 1) * 255).astype(np.uint8))
    labels = np.zeros(len(scene.points), dtype=np.uint8)
    labels[scene.region_ids] = 1
    hand_idx, hand_kind = _indices(scene.hand_faces)
    index_types.append(hand_kind)
    cam = region_camera(scene)
    return {
        "format": VIEWER_FORMAT,
        "box": box,
        "indexTypes": sorted(set(index_types)),
        "object": obj,
        "patch": patch,
        "points": {"positions": _b64(quantise(scene.points, lo, step)), "region": _b64(labels)},
        "anchor": scene.anchor.tolist(),
        "camera": {"target": cam.target.tolist(), "back": cam.back.tolist(), "radius": float(cam.half_size)},
        "hands": {"faces": hand_idx, "indexType": hand_kind,
                  "vertices": [_b64(quantise(v, lo, step)) for v in scene.hand_vertices]},
        "grasps": [{"name": Path(str(g.get("mesh", f"grasp_{i:03d}"))).stem, "metrics": _clean(g.get("metrics") or {})}
                   for i, g in enumerate(scene.grasps)],
        "info": _clean(_info_rows(scene)),
        "colors": {"object": colors.OBJECT_RGB, "region": colors.REGION_RGB, "anchor": colors.ANCHOR_RGB,
                   "hand": colors.HAND_RGB, "background": colors.BACKGROUND_RGB},
    }


def _static(name: str) -> str:
    return resources.files("regiongrasp_cli.view").joinpath("static", name).read_text(encoding="utf-8")


def viewer_html(scene: ViewScene) -> str:
    """The page's text for a scene."""
    import html

    # '<' escaped inside the data block so no string in it can close the <script> element.
    data = json.dumps(viewer_payload(scene), separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    title = f"regiongrasp: {Path(str(scene.doc.get('mesh', {}).get('path', scene.folder.name))).name}"
    return Template(_static("template.html")).substitute(
        title=html.escape(title), css=_static("viewer.css"), js=_static("viewer.js"), data=data,
        region_css=colors.css(colors.REGION_RGB), anchor_css=colors.css(colors.ANCHOR_RGB),
        hand_css=colors.css(colors.HAND_RGB), object_css=colors.css(colors.OBJECT_RGB),
    )


def write_viewer(folder: str | Path, scene: ViewScene | None = None, atomic: bool = True) -> Path:
    """Write (or refresh) FOLDER/viewer.html atomically (plainly with atomic False, for a folder
    that is itself temporary); returns its path."""
    from regiongrasp_cli.outputs import atomic_write_bytes

    folder = Path(folder)
    scene = load_view_scene(folder) if scene is None else scene
    path = folder / VIEWER_NAME
    data = viewer_html(scene).encode("utf-8")
    if atomic:
        atomic_write_bytes(path, data)
    else:
        path.write_bytes(data)
    return path
