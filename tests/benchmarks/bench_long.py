"""Grasps at the ends of long objects: CR and region contact with the region at either end.

For each long family (tools with a handle, pans, knives, pens, long produce; wrenches from the
ood split), the first K objects of a split; two regions per object, centred on the surface
vertex farthest along the object's longest principal axis at either end; `generate -n N`
with default settings (screened). Prints per family the mean CR, strict region contact and
the share of grasps that passed the screen, then the total over every family.

    python tests/benchmarks/bench_long.py [--objects 3] [-n 20] [--weights W]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

FAMILIES = {"test": ("hammer", "screwdriver", "spatula", "brush", "pan", "knife", "pen", "produce-long"),
            "ood": ("wrench",)}


def end_points(vertices: np.ndarray) -> list[np.ndarray]:
    """The two vertices farthest along the longest principal axis, one at each end."""
    c = vertices - vertices.mean(0)
    axis = np.linalg.svd(c, full_matrices=False)[2][0]
    p = c @ axis
    return [vertices[int(p.argmax())], vertices[int(p.argmin())]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, default=3)
    ap.add_argument("-n", type=int, default=20)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import regiongrasp_cli as rg
    from regiongrasp_cli.objects.library import list_objects
    from regiongrasp_cli.synth import library

    model = rg.load_model(args.weights, threads=1)
    total = []
    print("| family | objects | CR (%) | region contact (%) | passed the screen (%) |")
    print("|---|---|---|---|---|")
    for split, families in FAMILIES.items():
        records = list_objects(split)
        for family in families:
            ids = [r.id for r in records if r.family == family][: args.objects]
            rows = []
            for oid in ids:
                mesh = library.object_mesh(oid)
                v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
                for c in end_points(v):
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        r = model.generate((v, f), center=tuple(c), n=args.n, seed=args.seed)
                    passed = r.meta.get("screen", {}).get("kept_passing", float("nan"))
                    rows.append((float(np.mean(r.metrics["cr"])), float(np.mean(r.metrics["region_contact"])),
                                 passed / args.n))
            a = np.asarray(rows)
            total.append(a)
            print(f"| {family} | {len(ids)} | {100 * a[:, 0].mean():.1f} | {100 * a[:, 1].mean():.1f} | "
                  f"{100 * a[:, 2].mean():.1f} |", flush=True)
    a = np.concatenate(total)
    print(f"| all | {len(a) // 2} | {100 * a[:, 0].mean():.1f} | {100 * a[:, 1].mean():.1f} | {100 * a[:, 2].mean():.1f} |")


if __name__ == "__main__":
    main()
