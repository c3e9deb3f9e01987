"""Benchmark: whole-process times of `regiongrasp` against `python -c "import torch"`,
measured in the same run (medians of several runs, every case in turn so that load changes
hit all alike; wall and CPU time, the latter less sensitive to a shared machine), and the
in-process time of the network part.

    python tests/benchmarks/bench_generate.py [--repeats 5] [--weights W] [--skip-metrics] [--other-src DIR]

The metrics cases run `--repeats // 2` times each (use --repeats 10 for medians of 5): the
default outputs (the quick report), `--metrics full --no-simulate` and `--metrics full`; the
ten meshes with the default quick report once. `profile_generate.py` splits one run into its
stages.

Targets (issue 10): generate -n 20 at most 1.0 s over importing torch; ten meshes x 20 grasps
in one call at most 3 s over importing torch; the network part for 20 grasps at most 50 ms;
--help under 0.5 s.

- The ten meshes are one test-split object of each of ten families from the object library,
  written as OBJ files into a temporary folder before any timing; each gets `--point-index 0`.
- The network part is `GraspSampler.sample` for one object and region: ConditionNet once,
  20 latent samples decoded in one batch, the hand layer; in-process, 1 torch thread, after
  warm-up, median of `--network-repeats` calls (also split into its three parts).
- Every process runs with OMP_NUM_THREADS=1 unless --threads says otherwise, and with
  bytecode caching on (PYTHONDONTWRITEBYTECODE dropped from its environment), as an installed
  package runs: pip compiles a package's modules when it installs it, and an editable
  install writes them on its first run. Each one-mesh command runs once, untimed, before the
  timing, so that every source tree timed has its caches. Without them each process compiles about
  a hundred of the package's modules again (0.2-0.5 s here).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"
MUG_CENTER = "0,-0.04,0.045"
NUM_MESHES = 10


def run_once(cmd: list[str], env: dict) -> tuple[float, float]:
    """(wall seconds, CPU seconds: user + system of the process and its threads) of one run."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return wall, usage.ru_utime + usage.ru_stime


def timed_round_robin(cases: dict[str, tuple[list[str], int, dict]]) -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) seconds of each case, the cases run in turn (round robin), so a
    change in the machine's load falls on all of them alike."""
    runs: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
    for r in range(max(reps for _, reps, _ in cases.values())):
        for name, (cmd, reps, env) in cases.items():
            if r < reps:
                runs[name].append(run_once(cmd, env))
    return {name: (statistics.median(w for w, _ in rs), statistics.median(c for _, c in rs)) for name, rs in runs.items()}


def write_ten_meshes(folder: Path) -> list[Path]:
    """One test-split object of each of the first ten families (sorted), as OBJ files."""
    from regiongrasp_cli.objects.io import export_mesh
    from regiongrasp_cli.objects.library import list_objects, load_mesh

    first: dict[str, str] = {}
    for record in list_objects("test"):
        first.setdefault(record.family, record.id)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for family in sorted(first)[:NUM_MESHES]:
        path = folder / f"{first[family]}.obj"
        export_mesh(load_mesh(first[family]), path)
        paths.append(path)
    return paths


def network_times(weights: str | None, repeats: int, num_grasps: int = 20) -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) seconds of the network part for `num_grasps` on the mug, in this
    process with 1 torch thread (so the work runs in this thread: its CPU time is the time
    it would take on an idle core)."""
    import torch

    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    torch.set_num_threads(1)
    sampler = GraspSampler.load(weights, device="cpu")
    m = sampler.config
    obj = prepare_object(MUG, num_points=m.num_points, num_patches=m.o_enc.num_patches, patch_size=m.o_enc.patch_size)
    region = select_region(obj, center=tuple(float(v) for v in MUG_CENTER.split(",")))
    points, neigh, centers, mask, region_points = sampler._object_tensors(obj, region)
    noise = torch.randn(num_grasps, sampler.model.latent_dim, generator=torch.Generator().manual_seed(0))
    nb = sampler.asset.num_betas
    parts: dict[str, list[tuple[float, float]]] = {"sample (all three)": [], "condition": [], "decode": [], "hand layer": [],
                                                   "screened x8": []}
    from regiongrasp_cli.grasps.generate import GenerateOptions, grasp_set_for
    from regiongrasp_cli.grasps.screen import DEFAULT_OVERSAMPLE

    screened = GenerateOptions(num_grasps=num_grasps, oversample=DEFAULT_OVERSAMPLE)

    def clock() -> tuple[float, float]:
        return time.perf_counter(), time.thread_time()

    with torch.no_grad():
        for i in range(repeats + 5):  # the first 5 are warm-up
            c0 = clock()
            sampler.sample(obj, region, num_grasps, seed=i)
            c1 = clock()
            z_c, _ = sampler.model.condition(points, neigh, centers, mask, region_points)
            c2 = clock()
            decoded = sampler.model.decode(noise, z_c.expand(num_grasps, -1))
            c3 = clock()
            betas = decoded.betas[:, :nb] if decoded.betas is not None and nb else None
            sampler.hand_model(rotmats=decoded.rotmats, betas=betas, transl=decoded.transl)
            c4 = clock()
            grasp_set_for(sampler, obj, region, screened, seed=i)  # generate's default: decode 8 x, screen
            c5 = clock()
            if i >= 5:
                for key, (a, b) in zip(parts, ((c0, c1), (c1, c2), (c2, c3), (c3, c4), (c4, c5))):
                    parts[key].append((b[0] - a[0], b[1] - a[1]))
    return {key: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for key, v in parts.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--network-repeats", type=int, default=50)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--threads", type=int, default=1, help="OMP_NUM_THREADS of every timed process")
    ap.add_argument("--skip-metrics", action="store_true", help="time only the --no-metrics runs")
    ap.add_argument("--other-src", type=Path, default=None,
                    help="also time the --no-metrics runs (and, unless --skip-metrics, the one-mesh metrics runs) "
                         "with this source tree's package (e.g. an export of main), in turn with ours")
    args = ap.parse_args()

    def env_for(src: Path) -> dict:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["OMP_NUM_THREADS"] = str(args.threads)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(src), env.get("PYTHONPATH", "")) if p)
        return env

    env = env_for(ROOT / "src")
    cli = [sys.executable, "-m", "regiongrasp_cli"]
    extra = ["--weights", args.weights] if args.weights else []
    tmp = Path(tempfile.mkdtemp(prefix="bench-generate-"))
    meshes = write_ten_meshes(tmp / "meshes")  # outside any timing
    gen = [*cli, "generate", str(MUG), "--center", MUG_CENTER, "-n", "20", "--out", str(tmp / "run"), "--overwrite", *extra]
    ten = [*cli, "generate", *map(str, meshes), "--point-index", "0", "-n", "20", "--out", str(tmp / "ten"), "--overwrite", *extra]
    half = max(1, args.repeats // 2)
    load = os.getloadavg()
    baseline = "python -c 'import torch' (baseline)"
    cases = {
        baseline: ([sys.executable, "-c", "import torch"], args.repeats, env),
        "regiongrasp --help": ([*cli, "--help"], args.repeats, env),
        "generate -n 20 --no-metrics": ([*gen, "--no-metrics"], args.repeats, env),
        "10 meshes x 20 --no-metrics": ([*ten, "--no-metrics"], half, env),
    }
    if args.other_src is not None:
        other = env_for(args.other_src.resolve())
        cases.update({
            "other: regiongrasp --help": ([*cli, "--help"], args.repeats, other),
            "other: generate -n 20 --no-metrics": ([*gen, "--no-metrics"], args.repeats, other),
            "other: 10 meshes x 20 --no-metrics": ([*ten, "--no-metrics"], half, other),
        })
    if not args.skip_metrics:
        # The default outputs (the quick report), and the full report with and without the
        # simulation. The other tree gets its default (before --metrics: the full report).
        cases.update({
            "generate -n 20 (default outputs)": (gen, half, env),
            "generate -n 20 --metrics full --no-simulate": ([*gen, "--metrics", "full", "--no-simulate"], half, env),
            "generate -n 20 --metrics full (IV + sim)": ([*gen, "--metrics", "full"], half, env),
            "10 meshes x 20 (default outputs)": (ten, 1, env),
        })
        if args.other_src is not None:
            cases["other: generate -n 20 (default outputs)"] = (gen, half, other)
    targets = {"generate -n 20": 1.0, "10 meshes": 3.0, "other: generate": 1.0, "other: 10 meshes": 3.0}
    for name, (cmd, _, case_env) in cases.items():  # untimed: writes the bytecode caches
        if "10 meshes" not in name:  # the ten meshes import what one mesh does
            run_once(cmd, case_env)
    results = timed_round_robin(cases)
    torch_s, torch_cpu = results[baseline]
    rows = []
    for label, (seconds, cpu) in results.items():
        target = next((t for key, t in targets.items() if label.startswith(key)), None)
        if label == baseline:
            note = ""
        elif target is None:  # --help
            note = "(target < 0.5 s)"
        else:
            note = (f"= baseline + {seconds - torch_s:.2f} s (target <= +{target:.1f} s), x{seconds / torch_s:.2f};"
                    f" CPU {cpu:.2f} s = baseline + {cpu - torch_cpu:.2f} s")
        rows.append((label, seconds, note if label != baseline else f"CPU {cpu:.2f} s"))
    net = network_times(args.weights, args.network_repeats)
    print(f"load average at start {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, at end "
          + " ".join(f"{v:.2f}" for v in os.getloadavg()) + f"; OMP_NUM_THREADS={args.threads}")
    for label, seconds, note in rows:
        print(f"{label:44s} {seconds:6.2f} s   {note}")
    for label, (seconds, cpu) in net.items():
        note = {"sample": "(target <= 50 ms)", "screened": "(generate's default: up to 160 decoded, the screen, the parameters)"}.get(
            label.split(" ")[0], "")
        print(f"network part, 20 grasps: {label:19s} {seconds * 1000:6.1f} ms, CPU {cpu * 1000:6.1f} ms  {note}")


if __name__ == "__main__":
    main()
