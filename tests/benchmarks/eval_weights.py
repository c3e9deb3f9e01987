"""Evaluate weights on held-out objects in the layout of the paper's Table 1.

For each object of a ground-truth dataset (made by `regiongrasp synth` on the test or ood
split), take up to R of its ground-truth regions, generate S grasps per region with the
weights, and again with the region mask removed (the region-agnostic baseline), then
measure all three sets (generated, baseline, ground truth) with the metrics package.

    python tests/benchmarks/eval_weights.py --weights W --gt DATASET --out DIR \
        [--objects 12] [--regions 3] [--samples 20] [--workers 2]

Prints one table row per set and writes DIR/table.md and DIR/table.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def _gt_grasp_set(obj, region, rows, arrays, hand_model, asset):
    import torch

    from regiongrasp_cli.grasps.result import GraspSet

    t = lambda k: torch.as_tensor(arrays[k][rows], dtype=torch.float32)  # noqa: E731
    offset = torch.as_tensor(obj.frame.offset, dtype=torch.float32)
    with torch.no_grad():
        out = hand_model(global_orient=t("global_orient"), hand_pose=t("hand_pose"), betas=t("betas"),
                         transl=t("transl") - offset)  # into the model frame
    return GraspSet(
        obj=obj, region=region, hand_id=asset.hand_id, global_orient=arrays["global_orient"][rows],
        hand_pose=arrays["hand_pose"][rows], betas=arrays["betas"][rows],
        transl=(t("transl") - offset).numpy(), vertices=out.vertices.numpy(),
        faces=np.asarray(asset.faces), sealed_faces=np.asarray(asset.sealed_faces),
        vertex_sets={k: np.asarray(v) for k, v in asset.vertex_sets.items()}, meta={"source": "ground truth"},
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--gt", required=True, help="ground-truth grasp dataset folder")
    ap.add_argument("--out", required=True)
    ap.add_argument("--objects", type=int, default=12)
    ap.add_argument("--regions", type=int, default=3)
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import tempfile

    import torch

    from regiongrasp_cli.grasps.generate import GenerateOptions, grasp_set_for
    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.grasps.write import write_grasp_set
    from regiongrasp_cli.hand import HandModel
    from regiongrasp_cli.objects.io import export_mesh
    from regiongrasp_cli.objects.library import load_mesh
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region
    from regiongrasp_cli.grasps.dataset import read_grasp_dataset

    torch.set_num_threads(1)
    out = Path(args.out)
    for sub in ("generated", "baseline", "ground_truth"):
        (out / sub).mkdir(parents=True, exist_ok=False)
    data = read_grasp_dataset(args.gt).arrays
    sampler = GraspSampler.load(args.weights, device="cpu")
    hand_model = HandModel(sampler.asset)
    object_ids = list(dict.fromkeys(data["object_id"].tolist()))[: args.objects]
    mesh_dir = Path(tempfile.mkdtemp(prefix="eval-meshes-"))
    timings = {"network_s": [], "objects": len(object_ids)}
    for oid in object_ids:
        mesh_path = export_mesh(load_mesh(oid), mesh_dir / f"{oid}.obj")
        obj = prepare_object(mesh_path, seed=args.seed)
        rows = np.flatnonzero(data["object_id"] == oid)
        region_rows = rows[: args.regions]
        for j, row in enumerate(region_rows):
            region = select_region(obj, center=tuple(data["region_center"][row]))
            for sub, mask in (("generated", False), ("baseline", True)):
                opts = GenerateOptions(num_grasps=args.samples, seed=args.seed + j, mask_region=mask)
                start = time.perf_counter()
                grasps = grasp_set_for(sampler, obj, region, opts, args.seed + j)
                if sub == "generated":
                    timings["network_s"].append(time.perf_counter() - start)
                write_grasp_set(grasps, out / sub / f"{oid}_r{j}")
        for i, row in enumerate(rows):  # one folder per ground-truth grasp: each has its own region
            region = select_region(obj, center=tuple(data["region_center"][row]))
            write_grasp_set(_gt_grasp_set(obj, region, [row], data, hand_model, sampler.asset),
                            out / "ground_truth" / f"{oid}_g{i:02d}")

    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app

    runner = CliRunner()
    table = {}
    for sub in ("ground_truth", "generated", "baseline"):
        cmd = ["metrics", str(out / sub), "--workers", str(args.workers), "--json", "--out", str(out / sub)]
        if sub != "ground_truth":
            cmd += ["--ground-truth", str(out / "ground_truth")]
        result = runner.invoke(app, cmd)
        if result.exit_code != 0:
            raise SystemExit(f"metrics failed on {sub}: {result.output}")
        table[sub] = json.loads(result.stdout)
    cols = ["CR (%)", "region contact (%)", "CCA/IV (cm^-1)", "GDR", "DivDist (mm)", "IV mean (cm^3)", "GD median (cm)"]

    def cell(v):
        return "-" if v is None else f"{v:.2f}"

    lines = ["| set | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for sub, label in (("generated", "regiongrasp (these weights)"), ("baseline", "same, region mask removed"),
                       ("ground_truth", "synthesiser (ground truth)")):
        head = dict(table[sub].get("headline", table[sub]))
        if sub == "ground_truth":
            head["DivDist (mm)"] = None  # one grasp per region: no diversity to measure
        lines.append(f"| {label} | " + " | ".join(cell(head.get(c)) for c in cols) + " |")
    text = "\n".join(lines)
    print(text)
    print(f"network time per 20 grasps (median): {1000 * float(np.median(timings['network_s'])):.1f} ms")
    (out / "table.md").write_text(text + "\n")
    (out / "table.json").write_text(json.dumps({"args": vars(args), "table": table, "timings": timings}, indent=1, default=str))


if __name__ == "__main__":
    main()
