"""Dev tool: render hand meshes to PNG with matplotlib (not a test; matplotlib is a dev tool).

    PYTHONPATH=src python tests/hand/render_poses.py OUT_DIR [--hand open]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def render(vertices, faces, path, title="", highlight=None, views=((0, 90), (0, -90), (90, -90), (25, -50)), extra_points=None):
    """Save a PNG with one panel per (elev, azim) view; highlight: {vertex ids: colour}.

    Default views of the open hand: palmar (from +y), dorsal (from -y), radial (from +z),
    and an oblique one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    colours = np.tile(np.array([0.85, 0.72, 0.62]), (len(f), 1))
    for ids, colour in (highlight or {}).items():
        mask = np.isin(f, np.asarray(ids)).all(1)
        colours[mask] = colour
    fig = plt.figure(figsize=(5 * len(views), 5))
    for k, (elev, azim) in enumerate(views):
        ax = fig.add_subplot(1, len(views), k + 1, projection="3d")
        e, a = np.radians(elev), np.radians(azim)
        eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        shade = 0.35 + 0.65 * np.clip(np.abs(n @ eye), 0, 1)
        ax.add_collection3d(Poly3DCollection(tri, facecolors=colours * shade[:, None], edgecolor="none"))
        if extra_points is not None:
            p = np.asarray(extra_points)
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], c="k", s=8, depthshade=False)
        c = (v.max(0) + v.min(0)) / 2
        r = (v.max(0) - v.min(0)).max() / 2
        ax.set_xlim(c[0] - r, c[0] + r); ax.set_ylim(c[1] - r, c[1] + r); ax.set_zlim(c[2] - r, c[2] + r)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x"); ax.set_ylabel("y"); ax.set_zlabel("z")
        ax.set_title(f"{title} elev={elev} azim={azim}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv):
    import torch

    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.hand.poses import named_pose

    out = Path(argv[0]) if argv else Path("hand_renders")
    hand = argv[argv.index("--hand") + 1] if "--hand" in argv else "open"
    out.mkdir(parents=True, exist_ok=True)
    asset = load_hand(hand)
    model = HandModel(asset)
    hl = {tuple(asset.vertex_sets["thumb_pulp"]): (0.9, 0.1, 0.1)}
    for name in ("tip_index", "tip_middle", "tip_ring", "tip_little"):
        hl[tuple(asset.vertex_sets[name])] = (0.1, 0.3, 0.9)
    hl[tuple(asset.vertex_sets["palm"])] = (0.2, 0.7, 0.2)
    for pose in ("flat", "rest", "fist", "pinch"):
        go, hp = named_pose(asset, pose)
        with torch.no_grad():
            o = model(global_orient=torch.as_tensor(go)[None], hand_pose=torch.as_tensor(hp)[None])
        render(o.vertices[0].numpy(), asset.sealed_faces, out / f"{hand}_{pose}.png", title=pose, highlight=hl,
               extra_points=o.joints[0].numpy())
        print(out / f"{hand}_{pose}.png")


if __name__ == "__main__":
    main(sys.argv[1:])
