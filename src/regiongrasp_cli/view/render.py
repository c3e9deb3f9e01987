"""Offscreen PNG contact sheets of a generate output folder: one tile per grasp.

Each tile shows the object (grey, the condition region orange, its centre a blue dot) and one
hand, seen by the same fixed orthographic camera aimed at the region, so tiles compare
directly. Drawing is matplotlib's Agg backend (no display, no GPU): triangles are projected
here, shaded with a head light, and painted back to front (painter's algorithm) as one 2D
PolyCollection per tile. matplotlib is imported only when a sheet is drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import MAX_SHEET_PIXELS, MAX_SHEET_SIDE_PX, MAX_TILE_PX, check_count
from regiongrasp_cli.colors import ANCHOR_RGB, BACKGROUND_RGB, HAND_RGB, OBJECT_RGB, REGION_RGB
from regiongrasp_cli.view.scene import ViewScene, load_view_scene

# The camera sits this far (degrees) off the region normal, tilted towards world up.
VIEW_TILT_DEG = 55.0
TILE_PX = 320
MIN_TILE_PX = 32  # --tile-px at least (the most is limits.MAX_TILE_PX)
SHEET = "sheet.png"  # an output folder's contact sheet
PNG = (".png", "a PNG image")  # the one format written (`outputs.check_suffix`)
ANCHOR_RADIUS_M = 0.0025
CONTEXT_M = 0.08
MAX_COLS = 8
DRAW_MAX_FACES = 60_000  # object faces drawn per tile at most (`drawable`)


@dataclass(frozen=True)
class Camera:
    """Orthographic camera. target (3,) the point at the tile centre; right, up, back (3,)
    orthonormal (back points from the target towards the camera); half_size: half the tile's
    height in scene units."""

    target: np.ndarray
    right: np.ndarray
    up: np.ndarray
    back: np.ndarray
    half_size: float

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, 3) points -> (M, 2) tile coordinates in [-1, 1] when in view, and (M,) depth
        (larger is nearer the camera)."""
        rel = np.asarray(points, dtype=np.float64) - self.target
        xy = np.stack([rel @ self.right, rel @ self.up], axis=-1) / self.half_size
        return xy, rel @ self.back


def _perpendicular(n: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """Unit vector: hint made perpendicular to unit n (another axis if hint is nearly along n)."""
    for h in (hint, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        w = h - (h @ n) * n
        if np.linalg.norm(w) > 0.2:
            return w / np.linalg.norm(w)
    raise AssertionError("no perpendicular found")  # unreachable for a unit n


def region_camera(scene: ViewScene, tilt_deg: float = VIEW_TILT_DEG, margin: float = 1.12) -> Camera:
    """The fixed camera of a sheet: looks at the region centre from VIEW_TILT_DEG off the region
    normal (towards world +z), framing every hand and the object within CONTEXT_M of the
    region centre."""
    n = scene.region_normal
    w = _perpendicular(n, np.array([0.0, 0.0, 1.0]))
    t = math.radians(tilt_deg)
    back = math.cos(t) * n + math.sin(t) * w
    back /= np.linalg.norm(back)
    up = _perpendicular(back, np.array([0.0, 0.0, 1.0]))  # world +z up on the tile where it can be
    right = np.cross(up, back)
    hands = scene.hand_vertices.reshape(-1, 3).astype(np.float64)
    centre = 0.5 * (hands.min(axis=0) + hands.max(axis=0))
    # Aim between the region centre and the hands' box centre, then fit every hand.
    target = 0.5 * (scene.anchor + centre)
    probe = Camera(target, right, up, back, 1.0)
    pts = scene.points.astype(np.float64)
    context = pts[np.linalg.norm(pts - scene.anchor, axis=1) <= CONTEXT_M / scene.unit_scale]
    xy, _ = probe.project(np.concatenate([hands, scene.anchor[None], context]))
    half = float(np.abs(xy).max()) * margin
    return Camera(target, right, up, back, max(half, 1e-9))


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) unit normals of (F, 3) faces of (V, 3) vertices (zero for degenerate faces)."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def shade(rgb: np.ndarray, normals: np.ndarray, cam: Camera, two_sided: bool) -> np.ndarray:
    """(F, 3) colours lit by a light just above the camera; (F, 3) base rgb in [0, 1]."""
    light = cam.back + 0.35 * cam.up - 0.2 * cam.right
    light = light / np.linalg.norm(light)
    lam = normals @ light
    lam = np.abs(lam) if two_sided else np.clip(lam, 0.0, None)
    return np.clip(rgb * (0.45 + 0.55 * lam)[:, None], 0.0, 1.0)


def tile_triangles(scene: ViewScene, grasp: int, cam: Camera) -> tuple[np.ndarray, np.ndarray]:
    """The tile's triangles in paint order: (T, 3, 2) tile coordinates and (T, 3) colours.

    Faces wholly outside the tile are dropped, and so are back faces of closed meshes (the
    sealed hand; the object when it is watertight)."""
    tris, colours, depths = [], [], []

    def add(vertices, faces, rgb, two_sided):
        rgb = np.broadcast_to(np.asarray(rgb, dtype=np.float64), (len(faces), 3))
        xy, depth = cam.project(vertices)
        corner = xy[faces]  # (F, 3, 2)
        keep = (corner.max(axis=1) > -1.0).all(axis=1) & (corner.min(axis=1) < 1.0).all(axis=1)
        normals = face_normals(vertices, faces)
        if not two_sided:  # a closed mesh: faces turned away from the camera are hidden
            keep &= normals @ cam.back > 0
        tris.append(corner[keep])
        depths.append(depth[faces[keep]].mean(axis=1))
        colours.append(shade(rgb[keep], normals[keep], cam, two_sided))

    if scene.object_vertices is not None:
        closed = scene.object_closed
        keep = ~scene.patch_source if len(scene.patch_source) else slice(None)
        add(scene.object_vertices, scene.object_faces[keep], OBJECT_RGB, not closed)
        inside = scene.patch_weight[scene.patch_faces].mean(axis=1) >= 0.5
        rgb = np.where(inside[:, None], np.array(REGION_RGB), np.array(OBJECT_RGB))
        add(scene.patch_vertices, scene.patch_faces, rgb, not closed)
    add(scene.hand_vertices[grasp].astype(np.float64), scene.hand_faces, HAND_RGB, False)
    marker = anchor_marker(scene)
    add(*marker, ANCHOR_RGB, False)
    tri = np.concatenate(tris)
    order = np.argsort(np.concatenate(depths), kind="stable")  # far first
    return tri[order], np.concatenate(colours)[order]


def anchor_marker(scene: ViewScene, radius_m: float = ANCHOR_RADIUS_M) -> tuple[np.ndarray, np.ndarray]:
    """A small sphere at the region centre: (V, 3) vertices, (F, 3) faces, scene units."""
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=1, radius=radius_m / scene.unit_scale)
    return np.asarray(ball.vertices) + scene.anchor, np.asarray(ball.faces, dtype=np.int64)


def _metric_lines(scene: ViewScene, grasp: int, limit: int = 2) -> list[str]:
    """Up to `limit` of a grasp's metrics as 'name value' lines (numbers to 3 digits)."""
    metrics = scene.grasps[grasp].get("metrics") or {}
    lines = []
    for key, value in list(metrics.items())[:limit]:
        if isinstance(value, float):
            value = f"{value:.3g}"
        lines.append(f"{key} {value}")
    return lines


def sheet_layout(num: int, cols: int | None) -> tuple[int, int]:
    """(rows, cols) of a sheet of num tiles; cols defaults to about a square sheet."""
    if cols is None:
        cols = min(MAX_COLS, max(1, math.ceil(math.sqrt(num))))
    cols = max(1, min(cols, num))
    return math.ceil(num / cols), cols


def check_tile_px(tile_px: int) -> int:
    """tile_px if MIN_TILE_PX <= tile_px <= MAX_TILE_PX, else InputError naming --tile-px."""
    return check_count(tile_px, "--tile-px", MAX_TILE_PX, minimum=MIN_TILE_PX)


def check_sheet(num: int, cols: int | None, tile_px: int) -> tuple[int, int]:
    """(rows, cols) of `sheet_layout` once the tile size and the whole sheet are within bounds
    (MAX_SHEET_SIDE_PX a side, MAX_SHEET_PIXELS in all); InputError naming the option otherwise."""
    check_tile_px(tile_px)
    if cols is not None and (isinstance(cols, bool) or not isinstance(cols, int) or cols <= 0):
        raise InputError(f"--cols must be positive, got {cols}")
    rows, ncols = sheet_layout(num, cols)
    width, height = ncols * tile_px, rows * tile_px
    if max(width, height) > MAX_SHEET_SIDE_PX or width * height > MAX_SHEET_PIXELS:
        raise InputError(f"a sheet of {num} tiles of {tile_px} px in {ncols} columns is {width} x {height} pixels; "
                         f"the limit is {MAX_SHEET_SIDE_PX} a side and {MAX_SHEET_PIXELS // 10**6} Mpx in all: "
                         "pass a smaller --tile-px (or another --cols)")
    return rows, ncols


def render_scene(scene: ViewScene, out: str | Path, cols: int | None = None, tile_px: int = TILE_PX,
                 grasps: list[int] | None = None) -> Path:
    """Draw a contact sheet of `scene` to the PNG file `out` (written atomically)."""
    # The Agg canvas directly: no pyplot, no global backend switch, no display needed.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    from regiongrasp_cli.outputs import atomic_write_bytes, check_suffix

    out = check_suffix(out, *PNG)
    indices = list(range(scene.num_grasps)) if grasps is None else list(grasps)
    if not indices:
        raise InputError(f"{scene.folder} has no grasps to render")
    rows, ncols = check_sheet(len(indices), cols, tile_px)
    cam = region_camera(scene)
    scene = drawable(scene)
    dpi = 100
    fig = Figure(figsize=(ncols * tile_px / dpi, rows * tile_px / dpi), dpi=dpi, facecolor=BACKGROUND_RGB)
    FigureCanvasAgg(fig)
    for slot, g in enumerate(indices):
        r, c = divmod(slot, ncols)
        ax = fig.add_axes((c / ncols, 1 - (r + 1) / rows, 1 / ncols, 1 / rows))
        ax.set_xlim(-1, 1)
        ax.set_ylim(-1, 1)
        ax.set_aspect("equal")
        ax.set_axis_off()
        if scene.object_vertices is None:  # a point-cloud input: its points, under the hand
            xy, _ = cam.project(scene.points)
            in_region = np.zeros(len(xy), dtype=bool)
            in_region[scene.region_ids] = True
            ax.scatter(*xy[~in_region].T, s=1.5, color=OBJECT_RGB, linewidths=0, zorder=1)
            ax.scatter(*xy[in_region].T, s=2.0, color=REGION_RGB, linewidths=0, zorder=1)
        tri, rgb = tile_triangles(scene, g, cam)
        # Edges in the face colour close the hairline seams between neighbouring faces.
        ax.add_collection(PolyCollection(tri, facecolors=rgb, edgecolors=rgb, linewidths=0.3, antialiased=True,
                                         zorder=2), autolim=False)
        font = max(5.0, tile_px / 42)
        ax.text(0.02, 0.98, f"grasp {g}", transform=ax.transAxes, fontsize=font * 1.15, va="top", ha="left",
                weight="bold", clip_on=True)
        ax.text(0.02, 0.02, "\n".join(_metric_lines(scene, g)), transform=ax.transAxes, fontsize=font,
                va="bottom", ha="left", color="0.25", clip_on=True)
    buf = _png_bytes(fig)
    atomic_write_bytes(out, buf)
    return out


def drawable(scene: ViewScene, max_faces: int = DRAW_MAX_FACES) -> ViewScene:
    """The scene with its object (outside the region patch) and the patch each decimated to
    at most max_faces for drawing (`geometry.decimate`): a 2M-face mesh drawn whole in every tile took 14 GB
    and 230 s for 20 tiles; at a few hundred pixels a tile, the difference cannot be seen."""
    from dataclasses import replace

    from regiongrasp_cli.geometry.decimate import cluster_decimate

    if scene.object_vertices is None or len(scene.object_faces) + len(scene.patch_faces) <= max_faces:
        return scene
    keep = ~scene.patch_source if len(scene.patch_source) else slice(None)
    v, f, _ = cluster_decimate(scene.object_vertices, scene.object_faces[keep], max_faces)
    pv, pf, pw = scene.patch_vertices, scene.patch_faces, scene.patch_weight
    if len(pf):
        pv, pf, pw = cluster_decimate(pv, pf, max_faces, pw)
    return replace(scene, object_vertices=v, object_faces=f, patch_source=np.zeros(0, dtype=bool),
                   patch_vertices=pv, patch_faces=pf, patch_weight=np.asarray(pw, dtype=np.float32))


def _png_bytes(fig) -> bytes:
    import io

    stream = io.BytesIO()
    fig.savefig(stream, format="png", facecolor=fig.get_facecolor())
    return stream.getvalue()


def default_sheet(folder: str | Path) -> Path:
    """Where an output folder's contact sheet goes unless told otherwise: FOLDER/sheet.png
    (refreshed by each render)."""
    return Path(folder) / SHEET


def render_sheet(folder: str | Path, out: str | Path | None = None, cols: int | None = None,
                 tile_px: int = TILE_PX) -> Path:
    """Read an output folder and draw its contact sheet (default `default_sheet(folder)`);
    tile_px: MIN_TILE_PX..MAX_TILE_PX (checked before the folder is read)."""
    check_tile_px(tile_px)
    scene = load_view_scene(folder)
    return render_scene(scene, default_sheet(folder) if out is None else out, cols=cols, tile_px=tile_px)
