"""Choosing the torch device from `--device auto|cpu|cuda` (one rule for every command)."""

from __future__ import annotations

from regiongrasp_cli.errors import InputError


def resolve_device(device: str) -> str:
    """'auto' -> 'cuda' when torch sees a CUDA device, else 'cpu'; refuse anything else or an
    absent CUDA device with an InputError naming --device."""
    import torch

    if device not in ("auto", "cpu", "cuda"):
        raise InputError(f"--device must be auto, cpu or cuda, got {device!r}")
    if device == "cuda" and not torch.cuda.is_available():
        raise InputError("--device cuda asked for, but this torch build sees no CUDA device")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return device
