"""Benchmark the RegionGrasp-CVAE configs on this CPU: parameter counts, training samples/s
(the real Trainer step: hand layer for ground truth and prediction, forward, backward,
AdamW), inference grasps/s (one condition, 20 latent samples decoded, hand layer).

    PYTHONPATH=src python tests/benchmarks/bench_model.py [--configs cpu paper] [--repeats 5]

Medians of several runs with torch.set_num_threads(2) (BENCH_THREADS=1 for one thread). The
machine is shared with other developers, so figures are noisy; rerun when it is quiet.
Under contention one thread was 3-5x faster than two here (OpenMP threads waiting on each other).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "train"))

from conftest import TinyHand, make_dataset  # noqa: E402  (synthetic grasps on a sphere and a box)

from regiongrasp_cli.train.config import load_config  # noqa: E402
from regiongrasp_cli.train.dataset import load_training_data  # noqa: E402
from regiongrasp_cli.train.handspec import load_hand_spec, make_hand_spec  # noqa: E402
from regiongrasp_cli.train.loop import Trainer  # noqa: E402


def hand_for(cfg):
    try:
        return load_hand_spec("open", cfg.model.h_enc.num_points), "open hand (regiongrasp_cli.hand)"
    except Exception as exc:  # the hand layer not merged yet
        hand = TinyHand(num_vertices=1609)
        return make_hand_spec(hand, "tiny-hand", 10, np.arange(100, 140), cfg.model.h_enc.num_points), f"stand-in 1609-vertex hand ({exc})"


def bench(name: str, repeats: int, batch: int, tmp: Path) -> dict:
    cfg = load_config(name, [f"train.batch_size={batch}", "train.val_fraction=0.0", "train.val_every=0",
                             "train.checkpoint_every=0"])
    hand, hand_note = hand_for(cfg)
    ds = tmp / f"grasps-{name}"
    if not ds.exists():
        make_dataset(ds, num_grasps=max(64, 2 * batch), num_points=cfg.model.num_points)
    import warnings

    m = cfg.model
    data = load_training_data(ds, num_points=m.num_points, num_patches=m.o_enc.num_patches, patch_size=m.o_enc.patch_size,
                              region_size=m.region_size,
                              region_fn=lambda p, n, c, i, r, k: np.argsort(np.linalg.norm(p[c] - r, axis=1))[:k])
    object.__setattr__(data, "hand_id", hand.hand_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trainer = Trainer(cfg, data, hand, tmp / f"run-{name}", progress=False)
    total = sum(p.numel() for p in trainer.model.parameters())
    trainable = sum(p.numel() for p in trainer.model.parameters() if p.requires_grad)
    rows = trainer.epoch_batches(0)[0]
    trainer.train_step(rows)  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        trainer.train_step(rows)
        times.append(time.perf_counter() - t)
    step = statistics.median(times)
    # inference: condition once (O-Enc + CRE), decode 20 samples, hand layer
    model = trainer.model.eval()
    b = data.batch(torch.tensor([0]))
    inf = []
    with torch.no_grad():
        for _ in range(repeats):
            t = time.perf_counter()
            z_c, _ = model.condition(b["obj_points"], b["neighborhoods"], b["centers"], b["region_mask"], b["region_points"])
            hand_params = model.decode(torch.randn(20, model.latent_dim), z_c.expand(20, -1))
            hand.vertices(hand_params.rotmats, hand_params.betas, hand_params.transl)
            inf.append(time.perf_counter() - t)
    return {"config": name, "params_total": total, "params_trainable": trainable, "batch": batch,
            "train_step_s": step, "train_samples_per_s": batch / step, "infer_20_ms": 1000 * statistics.median(inf),
            "infer_grasps_per_s": 20 / statistics.median(inf), "frozen_o_enc": cfg.train.freeze_o_enc, "hand": hand_note}


def bench_pretrain(name: str, repeats: int, batch: int, tmp: Path) -> dict:
    """Point-MAE step (augment, group, mask, forward, backward, AdamW) on synthetic clouds."""
    from regiongrasp_cli.train.pretrain import Pretrainer

    cfg = load_config(name, [f"pretrain.batch_size={batch}"])
    g = np.random.default_rng(0)
    clouds = (g.normal(size=(2 * batch + 8, cfg.model.num_points, 3)) * 0.04).astype(np.float32)
    pre = Pretrainer(cfg, clouds, tmp / f"pre-{name}", progress=False)
    rows = pre.epoch_batches(0)[0]
    pre.train_step(rows)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        pre.train_step(rows)
        times.append(time.perf_counter() - t)
    step = statistics.median(times)
    return {"config": name, "pretrain_samples_per_s": batch / step, "step_s": step,
            "params": sum(p.numel() for p in pre.model.parameters())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--configs", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--pretrain", action="store_true", help="also time a Point-MAE pretraining step")
    args = ap.parse_args()
    torch.set_num_threads(int(__import__("os").environ.get("BENCH_THREADS", "2")))
    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.configs:
            r = bench(name, args.repeats if name != "paper" else min(args.repeats, 3), args.batch, Path(tmp))
            print(f"{r['config']:>6}: {r['params_total'] / 1e6:.2f} M params ({r['params_trainable'] / 1e6:.2f} M trainable, "
                  f"O-Enc frozen: {r['frozen_o_enc']}); train {r['train_samples_per_s']:.1f} samples/s "
                  f"(batch {r['batch']}, {r['train_step_s']:.2f} s/step); inference {r['infer_grasps_per_s']:.0f} grasps/s "
                  f"({r['infer_20_ms']:.0f} ms for 20); hand: {r['hand']}", flush=True)
            if args.pretrain:
                p = bench_pretrain(name, args.repeats if name != "paper" else min(args.repeats, 3), args.batch, Path(tmp))
                print(f"{p['config']:>6}: pretrain {p['pretrain_samples_per_s']:.1f} objects/s (batch {args.batch}, "
                      f"{p['step_s']:.2f} s/step, Point-MAE {p['params'] / 1e6:.2f} M params)", flush=True)


if __name__ == "__main__":
    main()
