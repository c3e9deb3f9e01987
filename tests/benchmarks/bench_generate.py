"""Benchmark: whole-process times of `regiongrasp` against `python -c "import torch"`,
measured in the same run (medians of several runs; the machine is shared and noisy).

    python tests/benchmarks/bench_generate.py [--repeats 5] [--weights W]

Targets (issue 10): generate -n 20 at most 1.0 s over importing torch; --help under 0.5 s.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MUG = ROOT / "examples" / "mug.obj"


def timed(cmd: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--weights", default=None)
    args = ap.parse_args()
    cli = [sys.executable, "-m", "regiongrasp_cli"]
    extra = ["--weights", args.weights] if args.weights else []
    out = Path(tempfile.mkdtemp()) / "run"
    gen = [*cli, "generate", str(MUG), "--center", "0,-0.04,0.045", "-n", "20", "--out", str(out), "--overwrite", *extra]
    torch_s = timed([sys.executable, "-c", "import torch"], args.repeats)
    help_s = timed([*cli, "--help"], args.repeats)
    bare_s = timed([*gen, "--no-metrics"], args.repeats)
    nosim_s = timed([*gen, "--no-simulate"], max(1, args.repeats // 2))
    full_s = timed(gen, max(1, args.repeats // 2))
    print(f"python -c 'import torch' (baseline)      {torch_s:6.2f} s")
    print(f"regiongrasp --help                       {help_s:6.2f} s   (target < 0.5 s)")
    print(f"generate -n 20 --no-metrics              {bare_s:6.2f} s   = baseline + {bare_s - torch_s:.2f} s (target <= +1.0 s)")
    print(f"generate -n 20 --no-simulate (metrics)   {nosim_s:6.2f} s   = baseline + {nosim_s - torch_s:.2f} s")
    print(f"generate -n 20 (metrics + simulation)    {full_s:6.2f} s   = baseline + {full_s - torch_s:.2f} s")


if __name__ == "__main__":
    main()
