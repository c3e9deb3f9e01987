"""Run plumbing shared by `regiongrasp train` (`loop`) and `regiongrasp pretrain` (`pretrain`):
opening a run folder (fresh or resumed), the torchrun process group, SIGINT/SIGTERM turned
into a stop between steps, the CSV log, the step reports (`StepCallback`: the command
draws them as a progress bar), the learning-rate schedule and the divergence check."""

from __future__ import annotations

import csv
import math
import os
import signal
from pathlib import Path
from typing import Callable

import torch
import torch.distributed as dist

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.train.checkpoint import latest_checkpoint, non_finite
from regiongrasp_cli.train.config import RunConfig, config_from_text, with_max_steps


def lr_factor(step: int, warmup: int, total: int, min_ratio: float) -> float:
    """Linear warm-up over `warmup` steps, then cosine from 1 to `min_ratio` at `total`."""
    if warmup > 0 and step < warmup:
        return (step + 1) / warmup
    span = max(1, total - warmup)
    t = min(1.0, (step - warmup) / span)
    return min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + math.cos(math.pi * t))


class Stopper:
    """Turns SIGINT / SIGTERM into a flag checked between steps (main thread only);
    `signum` keeps which signal asked (0: none)."""

    def __init__(self) -> None:
        self.requested = False
        self.signum = 0
        self._old = {}

    def __enter__(self):
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.requested = True
        self.signum = self.signum or int(signum)

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def dist_info() -> tuple[int, int]:
    """(rank, world size) of this process; (0, 1) outside torchrun."""
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


def init_distributed() -> bool:
    """Join the torchrun process group when WORLD_SIZE > 1 (gloo on CPU, NCCL on CUDA)."""
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1 or dist.is_initialized():
        return dist.is_initialized()
    backend = "nccl" if torch.cuda.is_available() else "gloo"
    dist.init_process_group(backend)
    return True


class CsvLog:
    """Append-only CSV; on resume, rows past the checkpoint's step are dropped first."""

    def __init__(self, path: Path, resume_step: int, fields: list[str]):
        self.path = path
        self.fields = fields
        rows = []
        if path.is_file() and resume_step > 0:
            with path.open(newline="") as f:
                rows = [r for r in csv.DictReader(f) if int(r["step"]) <= resume_step]
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)

    def write(self, row: dict) -> None:
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.fields).writerow(row)


# progress(step, total_steps, note): what training and pretraining report after each step
# (note: the loss, and the best validation CR once there is one); the command draws the bar.
StepCallback = Callable[[int, int, str], None]


def step_note(loss: float, best_val_cr: float = -1.0) -> str:
    """The note of a step's progress report: 'loss 0.1234  best CR 0.567'."""
    return f"loss {loss:.4f}" + (f"  best CR {best_val_cr:.3f}" if best_val_cr >= 0 else "")


def check_diverged(what: str, step: int, loss: float, model: torch.nn.Module, lower: str) -> None:
    """After each step: InputError when its loss or any of `model`'s weights is NaN or inf,
    naming `lower` (the options to lower, e.g. the learning rates). Raised before anything of
    the step is written, so the earlier checkpoints and `latest` stay as they were."""
    if not math.isfinite(loss):
        why = f"loss {loss}"
    elif (bad := non_finite({n: w.detach() for n, w in model.named_parameters()})) is not None:
        why = f"tensor {bad!r} became NaN or inf"
    else:
        return
    raise InputError(f"{what} diverged at step {step} ({why}): lower {lower}; nothing of this step was saved")


def check_extension(step: int, total_steps: int) -> None:
    """A resumed run cannot be cut below the step its checkpoint reached."""
    if step > total_steps:
        raise InputError(f"the run is at step {step}; --max-steps {total_steps} would not extend it")


def open_run(config: RunConfig, run_dir: Path, resume: bool, device: str, *, section: str = "train",
             max_steps: int | None = None) -> tuple[RunConfig, Path | None, str]:
    """Shared start of training and pretraining: with `resume`, the run folder's own config
    and latest checkpoint (refused when there is none); without, refuse a folder that already
    holds a run. `max_steps` replaces `<section>.max_steps` (with `resume`: extends the run,
    finished or not). Under torchrun with CUDA each process takes the GPU of its local rank."""
    ckpt = None
    if resume:
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise InputError(f"nothing to resume in {run_dir} (no checkpoints/latest)")
        config = config_from_text((run_dir / "config.toml").read_text())
    elif (run_dir / "checkpoints").exists():
        raise InputError(f"{run_dir} already holds a run; pass --resume or choose another --out")
    if max_steps is not None:
        config = with_max_steps(config, section, max_steps)
    if init_distributed() and str(device).startswith("cuda"):
        device = f"cuda:{int(os.environ.get('LOCAL_RANK', '0'))}"  # one GPU per torchrun process
        torch.cuda.set_device(device)
    return config, ckpt, device
