"""Training checkpoints on disk, written atomically.

- weights: through `regiongrasp_cli.model.weights` (safetensors + metadata);
- trainer state: a plain dict (tensors, numbers, strings) for `torch.load(weights_only=True)`;
- a checkpoint is a folder `checkpoints/step-XXXXXXXX/` made under a temporary name and
  renamed; `checkpoints/latest` names the newest (replaced atomically);
- weights holding NaN or inf are never written nor restored (`non_finite`).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.weights import load_weights, save_weights, state_mismatch
from regiongrasp_cli.outputs import atomic_folder, atomic_path, atomic_write_text


def _atomic_torch_save(obj: dict, path: Path) -> None:
    with atomic_path(path) as tmp:
        torch.save(obj, tmp)


def non_finite(weights: dict[str, torch.Tensor]) -> str | None:
    """The name of the first floating tensor of `weights` holding NaN or inf, else None (one
    device sync for all tensors)."""
    floats = [(k, v) for k, v in weights.items() if v.is_floating_point() and v.numel()]
    if not floats:
        return None
    ok = torch.stack([torch.isfinite(v).all().to(floats[0][1].device) for _, v in floats]).cpu()
    return None if bool(ok.all()) else floats[int((~ok).nonzero()[0])][0]


def save_checkpoint(run_dir: str | os.PathLike, step: int, weights: dict[str, torch.Tensor],
                    metadata: dict[str, str], trainer_state: dict, keep: int = 3) -> Path:
    """Write checkpoints/step-<step>/ {weights.safetensors, trainer.pt}; update `latest`;
    keep the newest `keep` checkpoints. Weights with NaN or inf are refused (InputError)
    before anything is written, so `latest` keeps naming the last good checkpoint."""
    bad = non_finite(weights)
    if bad is not None:
        raise InputError(f"step {step}: tensor {bad!r} holds NaN or inf; no checkpoint written")
    ckpt_root = Path(run_dir) / "checkpoints"
    ckpt_root.mkdir(parents=True, exist_ok=True)
    name = f"step-{step:08d}"
    final = ckpt_root / name
    with atomic_folder(final, overwrite=True) as tmp:
        save_weights(tmp / "weights.safetensors", weights, metadata)
        _atomic_torch_save(trainer_state, tmp / "trainer.pt")
    atomic_write_text(ckpt_root / "latest", name + "\n")
    old = sorted(p for p in ckpt_root.glob("step-*") if p.is_dir())
    for p in old[:-keep]:
        shutil.rmtree(p, ignore_errors=True)
    return final


def latest_checkpoint(run_dir: str | os.PathLike) -> Path | None:
    pointer = Path(run_dir) / "checkpoints" / "latest"
    if not pointer.is_file():
        return None
    path = pointer.parent / pointer.read_text().strip()
    return path if (path / "trainer.pt").is_file() else None


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, torch.Tensor], dict[str, str], dict]:
    path = Path(path)
    weights, meta = load_weights(path / "weights.safetensors")
    state = load_trainer_state(path / "trainer.pt")
    return weights, meta, state


def load_trainer_state(path: Path) -> dict:
    """trainer.pt through `torch.load(weights_only=True)`: tensors, numbers and strings only,
    so a pickle that names any other callable is refused (InputError), never run."""
    import pickle
    import zipfile

    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        first = str(exc).split(".")[0]
        raise InputError(f"{path} is not a plain trainer state: refused by the safe loader ({first})") from None
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"{path} is truncated or not a checkpoint ({type(exc).__name__})") from None
    if not isinstance(state, dict) or "step" not in state:
        raise InputError(f"{path} is not a trainer state (no 'step')")
    return state


def restore_model_and_optimizer(path: str | os.PathLike, model: torch.nn.Module, optimizer: torch.optim.Optimizer,
                                weights: dict[str, torch.Tensor], state: dict, hint: str) -> None:
    """Load a checkpoint's weights and optimiser state; a checkpoint of another shape is one
    InputError (`hint` says what may differ, e.g. "another config or hand model?")."""
    problem = state_mismatch(model, weights)
    if problem is not None:
        raise InputError(f"{path}: checkpoint does not fit this run's model or optimiser ({hint}): {problem}")
    bad = non_finite(weights)
    if bad is not None:
        raise InputError(f"{path}: checkpoint tensor {bad!r} holds NaN or inf (the run diverged)")
    try:
        model.load_state_dict(weights)
        optimizer.load_state_dict(state["optimizer"])
    except (RuntimeError, KeyError, ValueError) as exc:
        first = " ".join(str(exc).split())[:200]
        raise InputError(f"{path}: checkpoint does not fit this run's model or optimiser ({hint}): {first}") from None
