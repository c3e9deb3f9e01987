"""Dev tool: render synthesised grasps (hand + object, thumb pulp in red) to a PNG grid.

    PYTHONPATH=src python tests/synth/render_grasps.py DATASET_DIR|ACCEPTED.npz OUT.png [--count 16] [--seed 0]

Reads a `regiongrasp synth` output folder (or the npz of accepted grasps that
tests/benchmarks/bench_synth.py --save writes), picks `count` random accepted grasps, rebuilds the
objects from their ids (procedural family/seed or example file) and draws each from two
views. Needs matplotlib (a dev tool, not a runtime dependency).
"""

from __future__ import annotations

import argparse

import numpy as np


def draw(ax, hand_v, hand_f, obj_v, obj_f, pulp_ids, target=None, elev=20, azim=30, title=""):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    def shade(tri, base):
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
        light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
        k = 0.45 + 0.55 * np.abs(n @ light)
        return np.clip(np.asarray(base)[None] * k[:, None], 0, 1)

    ot = obj_v[obj_f]
    ax.add_collection3d(Poly3DCollection(ot, facecolors=shade(ot, (0.55, 0.7, 0.95)), edgecolor="none", alpha=0.55))
    ht = hand_v[hand_f]
    colors = shade(ht, (0.95, 0.78, 0.62))
    pulp = np.zeros(len(hand_v), dtype=bool)
    pulp[pulp_ids] = True
    is_pulp = pulp[hand_f].any(1)
    colors[is_pulp] = shade(ht[is_pulp], (0.9, 0.1, 0.1))
    ax.add_collection3d(Poly3DCollection(ht, facecolors=colors, edgecolor="none", alpha=1.0))
    if target is not None:
        ax.scatter(*target, color="k", s=25, depthshade=False)
    allv = np.concatenate([hand_v, obj_v])
    c = (allv.max(0) + allv.min(0)) / 2
    r = (allv.max(0) - allv.min(0)).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    ax.set_title(title, fontsize=7)


def render_grid(items, path, cols=4, views=((20, 30), (20, 210))):
    """items: list of dicts with hand_v, hand_f, obj_v, obj_f, pulp_ids, target, title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = -(-len(items) // cols)
    fig = plt.figure(figsize=(cols * 2 * 2.2, rows * 2.2), dpi=110)
    for i, it in enumerate(items):
        for j, (e, a) in enumerate(views):
            ax = fig.add_subplot(rows, cols * len(views), i * len(views) + j + 1, projection="3d")
            draw(ax, it["hand_v"], it["hand_f"], it["obj_v"], it["obj_f"], it["pulp_ids"], it.get("target"),
                 elev=e, azim=a, title=it.get("title", "") if j == 0 else "")
    fig.subplots_adjust(left=0, right=1, top=0.97, bottom=0, wspace=0, hspace=0.05)
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    import torch

    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.dataset.format import read_grasp_dataset
    from regiongrasp_cli.synth.library import object_mesh

    ap = argparse.ArgumentParser()
    ap.add_argument("dataset")
    ap.add_argument("out")
    ap.add_argument("--count", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.dataset.endswith(".npz"):
        with np.load(args.dataset, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    else:
        data = read_grasp_dataset(args.dataset).arrays
    asset = load_hand("open")
    model = HandModel(asset)
    rng = np.random.default_rng(args.seed)
    n = len(data["object_id"])
    pick = rng.choice(n, size=min(args.count, n), replace=False)
    with torch.no_grad():
        out = model(
            global_orient=torch.as_tensor(data["global_orient"][pick]),
            hand_pose=torch.as_tensor(data["hand_pose"][pick]),
            transl=torch.as_tensor(data["transl"][pick]),
        )
    items, meshes = [], {}
    for k, i in enumerate(pick):
        oid = str(data["object_id"][i])
        if oid not in meshes:
            meshes[oid] = object_mesh(oid)
        m = meshes[oid]
        items.append(dict(hand_v=out.vertices[k].numpy(), hand_f=asset.faces, obj_v=np.asarray(m.vertices),
                          obj_f=np.asarray(m.faces), pulp_ids=asset.vertex_sets["thumb_pulp"],
                          target=data["region_center"][i], title=f"{oid} #{i}"))
    render_grid(items, args.out)


if __name__ == "__main__":
    main()
