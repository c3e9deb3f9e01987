"""Dev tool: overfit the cpu config on a few synthetic grasps of the example mug with the
open hand, then render ground truth, posterior reconstruction and prior samples to PNG.

    PYTHONPATH=src python tests/train/render_reconstruction.py OUT.png [steps]

Grasps: named poses (rest, pinch, fist) at random orientations, translated so the thumb
pulp's centroid sits 3 mm off a random surface point (the region centre). Not realistic
grasps; this checks that data, hand layer, model and losses line up in one frame.
"""

import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch
import trimesh

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from regiongrasp_cli.hand import HandModel, load_hand  # noqa: E402
from regiongrasp_cli.points.sample import sample_surface  # noqa: E402
from regiongrasp_cli.train.config import load_config  # noqa: E402
from regiongrasp_cli.dataset.format import write_grasp_dataset  # noqa: E402
from regiongrasp_cli.train.dataset import load_training_data  # noqa: E402
from regiongrasp_cli.train.handspec import make_hand_spec  # noqa: E402
from regiongrasp_cli.train.loop import Trainer, condition_hit_rate  # noqa: E402
from regiongrasp_cli.ops.rotations import random_rotations  # noqa: E402
from regiongrasp_cli.ops.rotations import matrix_to_axis_angle  # noqa: E402


def main(out: str, steps: int = 200) -> None:
    torch.set_num_threads(1)
    asset = load_hand("open")
    hand = HandModel(asset)
    mesh = trimesh.load(ROOT / "examples" / "mug.obj", force="mesh")
    s = sample_surface(mesh, 2048, seed=0)
    rng = np.random.default_rng(0)
    m = 8
    names = [n for n in ("rest", "pinch", "fist", "flat") if n in asset.poses]
    g = torch.Generator().manual_seed(0)
    rot = random_rotations(m, g)
    go = matrix_to_axis_angle(rot)
    hp = torch.stack([torch.as_tensor(asset.poses[names[i % len(names)]][3:]) for i in range(m)])
    pulp = torch.as_tensor(asset.vertex_sets["thumb_pulp"])
    with torch.no_grad():
        v = hand(global_orient=go, hand_pose=hp).vertices
    centres_idx = rng.integers(0, 2048, m)
    centres = torch.as_tensor(s.points[centres_idx])
    normals = torch.as_tensor(s.normals[centres_idx])
    transl = centres + 0.003 * normals - v[:, pulp].mean(1)
    arrays = {"object_id": np.array(["mug"] * m), "global_orient": go.numpy(), "hand_pose": hp.numpy(),
              "betas": np.zeros((m, 10), np.float32), "transl": transl.numpy(), "region_center": centres.numpy(),
              "region_size": np.full(m, 16)}
    tmp = Path(tempfile.mkdtemp())
    write_grasp_dataset(tmp / "g", arrays, hand_id=asset.hand_id, made={"by": "render_reconstruction"},
                        object_clouds={"mug": (s.points, s.normals)})
    cfg = load_config("cpu", ["train.batch_size=8", "train.val_fraction=0.0", "train.val_every=0",
                              "train.checkpoint_every=0", f"train.max_steps={steps}", "optim.warmup_steps=20",
                              "train.freeze_o_enc=false", "optim.lr_o_enc=5e-4"])
    c = cfg.model
    data = load_training_data(tmp / "g", num_points=2048, num_patches=c.o_enc.num_patches, patch_size=c.o_enc.patch_size,
                              region_size=c.region_size)
    spec = make_hand_spec(hand, asset.hand_id, 10, asset.vertex_sets["thumb_pulp"], c.h_enc.num_points)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = Trainer(cfg, data, spec, tmp / "run", progress=False)
    rows = torch.arange(m)
    for i in range(steps):
        p = tr.train_step(rows)
        if i % 50 == 0 or i == steps - 1:
            print(i, {k: round(x, 5) for k, x in p.items()}, flush=True)
    tr.model.eval()
    b = tr._batch(rows)
    with torch.no_grad():
        post = tr.model(b["obj_points"], b["neighborhoods"], b["centers"], b["region_mask"], b["region_points"],
                        b["hand_points"], torch.zeros(m, tr.model.latent_dim))
        rec = spec.vertices(post.hand.rotmats, post.hand.betas, post.hand.transl)
        prior = tr.model.sample(b["obj_points"], b["neighborhoods"], b["centers"], b["region_mask"], b["region_points"],
                                torch.randn(m, tr.model.latent_dim, generator=g))
        smp = spec.vertices(prior.rotmats, prior.betas, prior.transl)
    gt = b["gt_vertices"]
    cr_gt = condition_hit_rate(gt, spec.thumb_pulp, b["obj_points"], b["region_points"])
    cr_rec = condition_hit_rate(rec, spec.thumb_pulp, b["obj_points"], b["region_points"])
    print("vertex L1 of posterior mean reconstruction (mm):", float((rec - gt).abs().mean() * 1000))
    print("CR ground truth", cr_gt.tolist(), "reconstruction", cr_rec.tolist())
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(16, 8))
    for i in range(4):
        for row, (verts, title) in enumerate([(gt, "ground truth"), (rec, "reconstruction (z = mean)")]):
            ax = fig.add_subplot(2, 4, row * 4 + i + 1, projection="3d")
            pts = b["obj_points"][i].numpy()
            reg = b["region_points"][i].numpy()
            ax.scatter(*pts[~reg].T, s=0.5, c="0.7")
            ax.scatter(*pts[reg].T, s=2, c="tab:blue")
            hv = verts[i].numpy()
            ax.plot_trisurf(hv[:, 0], hv[:, 1], hv[:, 2], triangles=asset.faces, color="tab:orange", alpha=0.6, linewidth=0)
            pv = hv[spec.thumb_pulp.numpy()]
            ax.scatter(*pv.T, s=4, c="red")
            allp = np.concatenate([pts, hv])
            mid, half = allp.mean(0), (allp.max(0) - allp.min(0)).max() / 2
            ax.set_xlim(mid[0] - half, mid[0] + half); ax.set_ylim(mid[1] - half, mid[1] + half); ax.set_zlim(mid[2] - half, mid[2] + half)
            ax.set_title(f"grasp {i}: {title}", fontsize=9)
            ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print("wrote", out)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 200)
