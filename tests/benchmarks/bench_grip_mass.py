"""Benchmark: how the grip test's verdict depends on the object's weight and the grip's strength.

Takes one random accepted grasp on each of --objects random objects of the heavier families
of a synth folder (can, cylinder, bottle, box, ball, jar: objects that do get grasps) and
re-checks it (`synth.holding.recheck`, all six directions) four ways:

- as_is: the grip test's defaults (`physics.grip.GripSettings`: 500 kg/m^3, 0.3 N m a joint);
- heavy: the object's density raised so that it weighs --mass kg, the grip unchanged;
- heavy_scaled: as heavy, with the torque limit scaled by the weight ratio (never below 0.3);
- strong: the object as it is, with a 1.0 N m torque limit.

    PYTHONPATH=src python tests/benchmarks/bench_grip_mass.py [--src data/synth-train-v3] [--objects 30] [--mass 0.35]

Prints each grasp's held directions and largest displacement, then how many held each way.
"""

from __future__ import annotations

import argparse
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import trimesh

from regiongrasp_cli.hand import HandModel, load_hand
from regiongrasp_cli.objects.library import parse_id, split_pose
from regiongrasp_cli.physics.grip import GripSettings
from regiongrasp_cli.synth import library
from regiongrasp_cli.synth.filters import FilterConfig
from regiongrasp_cli.synth.holding import ObjectHolding, recheck
from regiongrasp_cli.synth.run import load_object_result

FAMILIES = {"can", "cylinder", "bottle", "box", "ball", "jar"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, default=Path("data/synth-train-v3"))
    ap.add_argument("--objects", type=int, default=30)
    ap.add_argument("--mass", type=float, default=0.35, help="kg, the heavy copies' weight")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    hand = HandModel(load_hand("open"))
    files = [p for p in sorted((args.src / "objects").glob("*.npz"))
             if parse_id(split_pose(p.stem)[0])[0] in FAMILIES]
    rng = random.Random(args.seed)
    rng.shuffle(files)
    picked = []
    for path in files:
        accepted = load_object_result(path).accepted
        if len(accepted["object_id"]):
            picked.append((path.stem, accepted, rng.randrange(len(accepted["object_id"]))))
        if len(picked) == args.objects:
            break
    held = {"as_is": 0, "heavy": 0, "heavy_scaled": 0, "strong": 0}
    base = GripSettings()
    for oid, accepted, row in picked:
        mesh, parts, sdf = library.object_geometry(oid)
        mesh = trimesh.Trimesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces), process=False)
        kg = mesh.volume * base.density
        ratio = args.mass / kg
        ways = {"as_is": base, "heavy": replace(base, density=base.density * ratio),
                "heavy_scaled": replace(base, density=base.density * ratio, torque_limit=base.torque_limit * max(1.0, ratio)),
                "strong": replace(base, torque_limit=1.0)}
        line = [f"{oid} {kg:.3f} kg"]
        for name, settings in ways.items():
            holding = ObjectHolding.build(f"{oid}:{name}", mesh, parts, hand, sdf=sdf, settings=settings)
            try:
                _, directions, worst = recheck(holding, hand, accepted, [row])[0]
            finally:
                holding.close()
            ok = directions >= 6 and worst < FilterConfig().max_grip_cm
            held[name] += ok
            line.append(f"{name} {int(directions)}/6 {worst:.2f} cm")
        print("  ".join(line), flush=True)
    for name, n in held.items():
        print(f"{name:13s} held {n} of {len(picked)}")


if __name__ == "__main__":
    main()
