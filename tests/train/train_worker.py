"""Helper process for the kill/resume test: train the tiny config (mode run | slow | resume)."""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from conftest import TinyHand, euclidean_region, tiny_overrides  # noqa: E402
from regiongrasp_cli.train import loop  # noqa: E402
from regiongrasp_cli.train.config import load_config  # noqa: E402
from regiongrasp_cli.train.handspec import make_hand_spec  # noqa: E402

dataset, run, steps, mode = sys.argv[1], Path(sys.argv[2]), sys.argv[3], sys.argv[4]
torch.set_num_threads(1)
if mode == "slow":  # leave time to be killed mid-run
    original = loop.Trainer.train_step

    def slow_step(self, rows):
        time.sleep(0.15)
        return original(self, rows)

    loop.Trainer.train_step = slow_step
cfg = load_config("cpu", tiny_overrides() + [f"train.max_steps={steps}", "train.checkpoint_every=4"])
hand = make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48)
result = loop.run_training(cfg, dataset, run, hand=hand, region_fn=euclidean_region, progress=False, resume=mode == "resume")
print(result.step, result.interrupted, file=sys.stderr)
