"""Where the wall time of one `regiongrasp generate` process goes: the CLI run in this process
with timers around its stages (cumulative wall seconds and calls), then the pybullet steps of
the same grasps split into collision detection and the rest.

    python tests/benchmarks/profile_generate.py [generate arguments]
    (default: examples/mug.obj --center 0,-0.04,0.045 -n 20 --out <tmp> --overwrite)

One run, so the figures move with the machine's load; use bench_generate.py for medians
against `import torch`. Timers nest (the metrics are inside "write the run folder"), so the
rows do not add up; "other" lines give what a stage spent outside its timed parts.
"""

from __future__ import annotations

import functools
import importlib
import os
import sys
import tempfile
import time
from pathlib import Path

T_START = time.perf_counter()
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

STAGES = [  # (module, attribute, label), in the order a run reaches them
    ("regiongrasp_cli.grasps.sampler", "GraspSampler.load", "load weights and hand"),
    ("regiongrasp_cli.points.prepare", "prepare_object", "load mesh, resample"),
    ("regiongrasp_cli.points.region", "select_region", "select region"),
    ("regiongrasp_cli.grasps.sampler", "GraspSampler.sample", "network (sample)"),
    ("regiongrasp_cli.rundir.write", "write_run", "write the run folder (with metrics)"),
    ("regiongrasp_cli.grasps.measure", "measure_folder", "metrics (measure_folder)"),
    ("regiongrasp_cli.rundir.read", "load_run", "  read the run folder"),
    ("regiongrasp_cli.metrics.evaluate", "evaluate_runs", "  per-grasp metrics"),
    ("regiongrasp_cli.metrics.evaluate", "object_signed_distances", "    hand vertices -> object SD (libigl)"),
    ("regiongrasp_cli.metrics.grasp", "interpenetration_volume", "    IV"),
    ("regiongrasp_cli.physics.simulate", "Simulator.__init__", "    pybullet import + client"),
    ("regiongrasp_cli.metrics.evaluate", "convex_parts", "    object shape (cached)"),
    ("regiongrasp_cli.physics.simulate", "Simulator._add_bodies", "    hand + object bodies"),
    ("regiongrasp_cli.physics.simulate", "Simulator._run", "    35 steps"),
    ("regiongrasp_cli.metrics.build", "build_report", "  summary, DivDist, k-means"),
    ("regiongrasp_cli.metrics.report", "write_report", "  report.json/.md/histograms"),
    ("regiongrasp_cli.view", "write_viewer", "viewer.html"),
]
TIMES: dict[str, list] = {}


def _wrap(module: str, attribute: str, label: str) -> None:
    owner = importlib.import_module(module)
    name = attribute
    if "." in attribute:
        cls, name = attribute.split(".")
        owner = getattr(owner, cls)
    inner = getattr(owner, name)

    @functools.wraps(inner)
    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            entry = TIMES.setdefault(label, [0.0, 0])
            entry[0] += time.perf_counter() - start
            entry[1] += 1

    setattr(owner, name, timed)


def collision_share(folder: Path) -> tuple[float, float]:
    """Seconds of pybullet collision detection alone and of the 35 steps, over the run's grasps
    (each step timed after a separate `performCollisionDetection`, which does the same work)."""
    from regiongrasp_cli.metrics.shapes import convex_parts
    from regiongrasp_cli.rundir.read import load_run
    from regiongrasp_cli.physics.simulate import Simulator

    run = load_run(folder)
    shape = convex_parts(run, False)
    sim = Simulator()
    p, c = sim.p, sim.client
    detect = step = 0.0
    for i in range(run.num_grasps):
        hand, hand_shape, obj, com = sim._add_bodies(run.vertices[i], run.faces, run.object_key, shape)
        p.setGravity(0, 0, -sim.settings.gravity, physicsClientId=c)
        for _ in range(sim.settings.steps):
            t0 = time.perf_counter()
            p.performCollisionDetection(physicsClientId=c)
            t1 = time.perf_counter()
            p.stepSimulation(physicsClientId=c)
            detect, step = detect + t1 - t0, step + time.perf_counter() - t1
        sim._remove(hand, hand_shape, obj)
    sim.close()
    return detect, step


def main() -> None:
    args = sys.argv[1:]
    out = Path(tempfile.mkdtemp(prefix="profile-generate-")) / "run"
    if not args:
        args = [str(ROOT / "examples" / "mug.obj"), "--center", "0,-0.04,0.045", "-n", "20"]
    if "--out" not in args and "-o" not in args:
        args += ["--out", str(out), "--overwrite"]
    else:
        out = Path(args[(args.index("--out") if "--out" in args else args.index("-o")) + 1])
    t0 = time.perf_counter()
    import torch  # noqa: F401  (the baseline of bench_generate.py)

    torch_s = time.perf_counter() - t0
    for module, attribute, label in STAGES:
        _wrap(module, attribute, label)
    from regiongrasp_cli.cli import app

    t0 = time.perf_counter()
    try:
        app(["generate", *args], standalone_mode=False)
    finally:
        cli_s = time.perf_counter() - t0
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; OMP_NUM_THREADS="
          f"{os.environ.get('OMP_NUM_THREADS', 'unset')}; args: {' '.join(args)}")
    print(f"{'import torch':45s} {torch_s:7.3f} s")
    print(f"{'generate command (after import torch)':45s} {cli_s:7.3f} s")
    for _, _, label in STAGES:
        if label in TIMES:
            seconds, calls = TIMES[label]
            print(f"{label:45s} {seconds:7.3f} s  x{calls}")
    if "    35 steps" in TIMES:
        detect, step = collision_share(out)
        print(f"{'re-run: collision detection alone':45s} {detect:7.3f} s  (of {step:.3f} s stepping)")


if __name__ == "__main__":
    main()
