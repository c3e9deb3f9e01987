"""Run under torchrun: train the tiny config a few steps with DDP; each rank saves its weights."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.distributed as dist  # noqa: E402

from conftest import TinyHand, euclidean_region, tiny_overrides  # noqa: E402
from regiongrasp_cli.train import loop  # noqa: E402
from regiongrasp_cli.model.weights import save_weights  # noqa: E402
from regiongrasp_cli.train.config import load_config  # noqa: E402
from regiongrasp_cli.train.handspec import make_hand_spec  # noqa: E402
from regiongrasp_cli.train.run import init_distributed  # noqa: E402

dataset, run = sys.argv[1], Path(sys.argv[2])
cfg = load_config("cpu", tiny_overrides() + ["train.max_steps=3"])
hand = make_hand_spec(TinyHand(), "tiny-hand", 10, np.arange(0, 96, 16)[3:] + 15, 48)
init_distributed()
rank = dist.get_rank()
m = cfg.model
from regiongrasp_cli.train.dataset import load_training_data  # noqa: E402

data = load_training_data(dataset, num_points=m.num_points, num_patches=m.o_enc.num_patches,
                          patch_size=m.o_enc.patch_size, region_size=m.region_size, region_fn=euclidean_region)
trainer = loop.Trainer(cfg, data, hand, run, progress=False)
save_weights(run.parent / f"init{rank}.safetensors", trainer.model.state_dict(), {})
rows = trainer.epoch_batches(0)[0]
result = trainer.fit()
save_weights(run.parent / f"rank{rank}.safetensors", trainer.model.state_dict(), {"rows": ",".join(map(str, rows.tolist()))})
dist.barrier()
dist.destroy_process_group()
