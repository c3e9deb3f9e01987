"""Shapes the object library lacks, each turned by a random rotation: what default
`generate` gives there, with the screen's push-out of sunk draws and without it.

Six trimesh solids (a torus of 5 / 1.5 cm radii, a 12 cm capsule of 3 cm radius, a cone of
4 cm radius and 12 cm height, a 6 x 4 x 15 cm box, an 8 x 12 x 18 cm ellipsoid, a cylinder of
2 cm radius and 14 cm with a 10 cm crossbar), each turned by a seeded uniform rotation; two
regions each (the benchmark's farthest-point anchors of the resampled cloud); `-n N` per
region, measured with the full metrics (grip test and force closure; no GD simulation).
Prints per shape the grasps that passed the screen, then over all: grip success, force
closure, CR, strict region contact (%), IV (cm^3).

    python tests/benchmarks/bench_shapes.py [-n 20] [--weights W]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np


def shapes() -> dict:
    """name -> trimesh.Trimesh (metres), turned by its seeded rotation about its centroid."""
    import trimesh
    from scipy.spatial.transform import Rotation

    bar = trimesh.creation.cylinder(radius=0.012, height=0.10)
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    bar.apply_translation([0, 0, 0.03])
    ellipsoid = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    ellipsoid.apply_scale([0.04, 0.06, 0.09])
    out = {
        "torus": trimesh.creation.torus(major_radius=0.05, minor_radius=0.015),
        "capsule": trimesh.creation.capsule(height=0.06, radius=0.03),
        "cone": trimesh.creation.cone(radius=0.04, height=0.12),
        "box": trimesh.creation.box(extents=[0.06, 0.04, 0.15]),
        "ellipsoid": ellipsoid,
        "crossbar": trimesh.boolean.union([trimesh.creation.cylinder(radius=0.02, height=0.14), bar]),
    }
    for i, (name, mesh) in enumerate(out.items()):
        rot = np.eye(4)
        rot[:3, :3] = Rotation.random(random_state=i).as_matrix()
        mesh.apply_translation(-mesh.centroid)
        mesh.apply_transform(rot)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=20)
    ap.add_argument("--weights", default=None)
    args = ap.parse_args()

    import regiongrasp_cli as rg
    from regiongrasp_cli.experiments.benchmark_generate import region_anchors
    from regiongrasp_cli.grasps import generate as gen
    from regiongrasp_cli.mesh.load import mesh_from_arrays
    from regiongrasp_cli.points.prepare import prepare_object

    from bench_hold import add_measured, holding_values, print_holding_table

    model = rg.load_model(args.weights, threads=1)
    settings = {"push-out": gen.PUSH_OUT_M, "without": 0.0}
    values = {n: holding_values() for n in settings}
    print("| shape | passed the screen, push-out | without |")
    print("|---|---|---|")
    for name, mesh in shapes().items():
        v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        points = prepare_object(mesh_from_arrays(v, f)).sample.points
        passed = {n: 0 for n in settings}
        for j, anchor in enumerate(region_anchors(points, 2)):
            for label, push in settings.items():
                gen.PUSH_OUT_M = push
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = model.generate((v, f), center=tuple(points[anchor]), n=args.n, seed=j, metrics="none")
                passed[label] += r.grasp_set.meta["screen"]["kept_passing"]
                add_measured(values[label], r)
        print(f"| {name} | {passed['push-out']} of {2 * args.n} | {passed['without']} of {2 * args.n} |", flush=True)
    gen.PUSH_OUT_M = settings["push-out"]
    print_holding_table(values)


if __name__ == "__main__":
    main()
