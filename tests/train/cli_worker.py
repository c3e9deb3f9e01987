"""Helper process for the signal test: `regiongrasp train ARGS...` through main(), with the tiny
stand-in hand and slowed steps (time to be signalled mid-run)."""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from conftest import TinyHand  # noqa: E402
from regiongrasp_cli.cli import main  # noqa: E402
from regiongrasp_cli.train import handspec, loop  # noqa: E402

torch.set_num_threads(1)
spec = handspec.make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48)
handspec.load_hand_spec = lambda name, num_points, mano_model=None: spec
original = loop.Trainer.train_step


def slow_step(self, rows):
    time.sleep(0.15)
    return original(self, rows)


loop.Trainer.train_step = slow_step
main(["train", *sys.argv[1:]])
