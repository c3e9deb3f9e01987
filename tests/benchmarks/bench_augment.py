"""What rotation augmentation (`train.rotation`) costs per training step on this CPU.

    PYTHONPATH=src python tests/benchmarks/bench_augment.py [--config cpu] [--repeats 7] [--bank 8]

The real Trainer step (batch 32, the open hand, the config's frozen O-Enc) with rotation
"none", "so3" with a fresh rotation per sample (a frozen O-Enc then encodes the turned
objects each step) and "so3" from a bank of Q rotations per object (tokens cached); the
modes' steps are interleaved so that the shared machine's load falls on all alike. Also the
parts: turning the hands, encoding 32 objects, and building the bank's token cache.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "train"))

from conftest import make_dataset  # noqa: E402  (synthetic grasps on a sphere and a box)

from regiongrasp_cli.train.augment import draw_rotations, turn_hands  # noqa: E402
from regiongrasp_cli.train.config import load_config  # noqa: E402
from regiongrasp_cli.train.dataset import load_training_data  # noqa: E402
from regiongrasp_cli.train.handspec import load_hand_spec  # noqa: E402
from regiongrasp_cli.train.loop import Trainer  # noqa: E402
from regiongrasp_cli.train.tokens import cached_tokens  # noqa: E402


def trainer_for(name: str, batch: int, tmp: Path, ds: Path, extra: list[str]) -> Trainer:
    cfg = load_config(name, [f"train.batch_size={batch}", "train.val_fraction=0.0", "train.val_every=0",
                             "train.checkpoint_every=0"] + extra)
    m = cfg.model
    data = load_training_data(ds, num_points=m.num_points, num_patches=m.o_enc.num_patches, patch_size=m.o_enc.patch_size,
                              region_size=m.region_size,
                              region_fn=lambda p, n, c, i, r, k: np.argsort(np.linalg.norm(p[c] - r, axis=1))[:k])
    hand = load_hand_spec(cfg.train.hand, m.h_enc.num_points)
    object.__setattr__(data, "hand_id", hand.hand_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Trainer(cfg, data, hand, tmp / f"run-{len(extra)}-{extra[-1] if extra else ''}", progress=False)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="cpu")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--bank", type=int, default=8)
    args = ap.parse_args()
    torch.set_num_threads(int(os.environ.get("BENCH_THREADS", "1")))
    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ.setdefault("REGIONGRASP_CACHE", str(tmp / "cache"))
        cfg = load_config(args.config)
        ds = make_dataset(tmp / "grasps", num_grasps=max(64, 2 * args.batch), num_points=cfg.model.num_points)
        modes = {"none": [], "so3, fresh (on-the-fly O-Enc)": ["train.rotation=so3"],
                 f"so3, bank {args.bank} (cached)": ["train.rotation=so3", f"train.rotation_bank={args.bank}"]}
        t0 = time.perf_counter()
        trainers = {k: trainer_for(args.config, args.batch, tmp, ds, v) for k, v in modes.items()}
        print(f"set-up {time.perf_counter() - t0:.1f} s", flush=True)
        rows = trainers["none"].epoch_batches(0)[0]
        times = {k: [] for k in modes}
        for t in trainers.values():
            t.train_step(rows)  # warm-up
        for _ in range(args.repeats):
            for k, t in trainers.items():
                s = time.perf_counter()
                t.train_step(rows)
                times[k].append(time.perf_counter() - s)
        base = statistics.median(times["none"])
        for k, v in times.items():
            med = statistics.median(v)
            print(f"{k:>32}: {med:.3f} s/step (median of {len(v)}; {100 * (med / base - 1):+.0f}% vs none), "
                  f"{args.batch / med:.1f} samples/s", flush=True)
        # the parts
        t = trainers["none"]
        b = t.data.batch(rows)
        rot = draw_rotations("so3", len(rows), torch.Generator().manual_seed(0))
        parts = {"turn hands": [], "encode 32 objects": []}
        for _ in range(args.repeats):
            s = time.perf_counter()
            turn_hands(t.hand, rot, b["global_orient"], b["hand_pose"], b["betas"], b["transl"])
            parts["turn hands"].append(time.perf_counter() - s)
            s = time.perf_counter()
            with torch.no_grad():
                t.model.object_tokens(b["neighborhoods"], b["centers"])
            parts["encode 32 objects"].append(time.perf_counter() - s)
        for k, v in parts.items():
            print(f"{k:>32}: {1000 * statistics.median(v):.0f} ms", flush=True)
        objects = t.data.objects
        bank = draw_rotations("so3", len(objects.ids) * args.bank, torch.Generator().manual_seed(0))
        s = time.perf_counter()
        tokens = cached_tokens(t.model, objects, t.device, bank.reshape(len(objects.ids), args.bank, 3, 3))
        per = (time.perf_counter() - s) / (len(objects.ids) * args.bank)
        print(f"{'bank cache':>32}: {1000 * per:.0f} ms and {tokens[0, 0].numel() * 4 / 1e3:.0f} kB per object copy",
              flush=True)


if __name__ == "__main__":
    main()
