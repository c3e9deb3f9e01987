"""A small controllability experiment: can the model put the thumb pulp on the asked region?

Synthetic grasps on procedural objects (every family x a few seeds): a named open-hand pose
(rest / pinch / fist / flat) at a random orientation, translated so the thumb pulp's centroid
sits 3 mm off a random surface point, which is the region centre. Not physical grasps; the
only thing to learn is region -> hand placement, which is what the CR rate measures.

    PYTHONPATH=src python tests/benchmarks/region_ablation.py OUT_DIR [steps] [seeds]

writes OUT_DIR/grasps, then trains the full cpu model (O-Enc frozen at random init) and the
PointNet baseline (Table 3 row 1) for `steps` steps each; their log.csv files hold the
validation CR rate on held-out objects. One torch thread each.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))


def make_grasps(out: Path, seeds: int, per_object: int = 20) -> Path:
    from regiongrasp_cli.hand import HandModel, load_hand
    from regiongrasp_cli.objects.families import family_names, make_object
    from regiongrasp_cli.ops.rotations import matrix_to_axis_angle
    from regiongrasp_cli.points.sample import sample_surface
    from regiongrasp_cli.dataset.format import write_grasp_dataset
    from regiongrasp_cli.ops.rotations import random_rotations

    asset = load_hand("open")
    hand = HandModel(asset)
    pulp = torch.as_tensor(asset.vertex_sets["thumb_pulp"])
    poses = [n for n in ("rest", "pinch", "fist", "flat") if n in asset.poses]
    g = torch.Generator().manual_seed(0)
    rng = np.random.default_rng(0)
    arrays = {k: [] for k in ("object_id", "global_orient", "hand_pose", "betas", "transl", "region_center", "region_size")}
    clouds = {}
    for fam in family_names():
        for seed in range(seeds):
            oid = f"{fam}-{seed}"
            s = sample_surface(make_object(fam, seed), 2048, seed=0)
            clouds[oid] = (s.points, s.normals)
            m = per_object
            go = matrix_to_axis_angle(random_rotations(m, g))
            hp = torch.stack([torch.as_tensor(asset.poses[poses[i % len(poses)]][3:]) for i in rng.permutation(m)])
            with torch.no_grad():
                v = hand(global_orient=go, hand_pose=hp).vertices
            i = rng.integers(0, 2048, m)
            c, n = torch.as_tensor(s.points[i]), torch.as_tensor(s.normals[i])
            arrays["object_id"] += [oid] * m
            arrays["global_orient"].append(go.numpy())
            arrays["hand_pose"].append(hp.numpy())
            arrays["betas"].append(np.zeros((m, 10), np.float32))
            arrays["transl"].append((c + 0.003 * n - v[:, pulp].mean(1)).numpy())
            arrays["region_center"].append(c.numpy())
            arrays["region_size"].append(np.full(m, 16))
    arrays = {k: (np.array(v) if k == "object_id" else np.concatenate(v)) for k, v in arrays.items()}
    return write_grasp_dataset(out, arrays, hand_id=asset.hand_id, object_clouds=clouds,
                               made={"by": "tests/benchmarks/region_ablation.py", "seeds": seeds, "per_object": per_object})


def main() -> None:
    out = Path(sys.argv[1])
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 500
    seeds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    grasps = out / "grasps"
    if not grasps.exists():
        make_grasps(grasps, seeds)
    common = ["--dataset", str(grasps), "--config", "cpu", "--threads", "1", "--max-steps", str(steps),
              "--set", "train.val_every=50",
              "--set", "train.val_fraction=0.15", "--set", "train.checkpoint_every=250", "--set", "optim.warmup_steps=50"]
    # "full": the cpu model with O-Enc frozen (the bundled weights' pretrained O-Enc, tokens
    # cached; a frozen random one is refused), so only CRE / H-Enc / HOI / VAE learn.
    # "pointnet": Table 3 row 1.
    runs = {"full": [],
            "pointnet": ["--set", "model.condition_net=false", "--set", "model.hoi_net=false",
                         "--set", "train.freeze_o_enc=false"]}
    procs = [subprocess.Popen([sys.executable, "-m", "regiongrasp_cli", "train", "--out", str(out / name), *common, *extra],
                              env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"})
             for name, extra in runs.items()]
    for p in procs:
        p.wait()


if __name__ == "__main__":
    main()
