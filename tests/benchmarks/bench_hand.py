"""Benchmark the hand layer: LBS forward for B=1024, forward+backward for B=256 (open hand).

    PYTHONPATH=src python tests/benchmarks/bench_hand.py [--repeats 7]

Prints the median and min of several timed runs (after one warm-up), 2 torch threads.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch


def _time(fn, repeats: int) -> list[float]:
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1e3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from regiongrasp_cli.hand import HandModel, load_hand

    model = HandModel(load_hand("open"))
    g = torch.Generator().manual_seed(0)

    def inputs(b: int, grad: bool):
        t = [torch.randn(b, 3, generator=g) * 0.5, torch.randn(b, 45, generator=g) * 0.3,
             torch.randn(b, 10, generator=g), torch.randn(b, 3, generator=g) * 0.1]
        return [x.requires_grad_(grad) for x in t]

    go, hp, betas, transl = inputs(1024, False)

    def fwd():
        with torch.no_grad():
            model(global_orient=go, hand_pose=hp, transl=transl)

    def fwd_betas():
        with torch.no_grad():
            model(global_orient=go, hand_pose=hp, betas=betas, transl=transl)

    go2, hp2, betas2, transl2 = inputs(256, True)

    def fwd_bwd():
        out = model(global_orient=go2, hand_pose=hp2, betas=betas2, transl=transl2)
        out.vertices.square().sum().backward()

    rows = [
        ("forward B=1024 (betas None)", _time(fwd, args.repeats)),
        ("forward B=1024 (with betas)", _time(fwd_betas, args.repeats)),
        ("forward+backward B=256 (with betas)", _time(fwd_bwd, args.repeats)),
    ]
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, V={model.num_vertices}, repeats {args.repeats}")
    for name, times in rows:
        print(f"{name:40s} median {statistics.median(times):7.1f} ms   min {min(times):7.1f} ms")


if __name__ == "__main__":
    main()
