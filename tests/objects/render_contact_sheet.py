"""Dev tool: render a contact sheet of library objects to PNG (matplotlib, not a test).

    PYTHONPATH=src python tests/objects/render_contact_sheet.py OUT.png [--per-family 4] [--families a,b] [--pose K]

--pose K draws each object in its resting pose K (`<id>@p<K>`; column j gets pose K + j).
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trimesh  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from regiongrasp_cli.colors import OBJECT_RGB  # noqa: E402


def draw(ax, mesh, title: str) -> None:
    # split big faces so matplotlib's per-face depth sort does not draw hidden faces on top
    for _ in range(3):
        tri = mesh.vertices[mesh.faces]
        longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(1)
        big = np.nonzero(longest > mesh.extents.max() / 16)[0]
        if len(big) == 0:
            break
        mesh = mesh.subdivide(face_index=big)
    tris = mesh.vertices[mesh.faces]
    light = np.array([0.4, -0.5, 0.8])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0, 1)
    r, g, b = OBJECT_RGB
    colors = np.column_stack([r * shade, g * shade, b * shade, np.ones_like(shade)])
    ax.add_collection3d(Poly3DCollection(tris, facecolors=colors, edgecolors="none"))
    lo, hi = mesh.bounds
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-60)
    ax.set_axis_off()
    e = np.sort(mesh.extents)[::-1] * 100
    ax.set_title(f"{title}\n{e[0]:.1f}x{e[1]:.1f}x{e[2]:.1f} cm", fontsize=7)


def main() -> None:
    from regiongrasp_cli.objects.library import all_families, list_objects, load_mesh

    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--per-family", type=int, default=4)
    parser.add_argument("--families", default="")
    parser.add_argument("--seed0", type=int, default=0)
    parser.add_argument("--pose", type=int, default=None)
    args = parser.parse_args()
    names = [n for n in args.families.split(",") if n] or all_families()
    n = args.per_family
    fig = plt.figure(figsize=(2.0 * n, 2.0 * len(names)), dpi=110)
    for i, name in enumerate(names):
        for j in range(n):
            records = list_objects(family=name)
            if j >= len(records):
                continue
            record = records[min(args.seed0 + j * max(1, len(records) // n), len(records) - 1)] if len(records) > n else records[j]
            ax = fig.add_subplot(len(names), n, i * n + j + 1, projection="3d")
            oid = record.id if args.pose is None else f"{record.id}@p{args.pose + j}"
            draw(ax, load_mesh(oid), f"{oid} ({record.split})")
    fig.tight_layout()
    fig.savefig(args.out)


if __name__ == "__main__":
    main()
