"""The model's weights on disk: safetensors with string metadata (format, config TOML,
hand_id, dataset hash, package version, step, what the file holds), written atomically.

Training checkpoints (`regiongrasp_cli.train.checkpoint`) and the trained-model loader
(`load`) both read and write weights through here.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from regiongrasp_cli import __version__
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.outputs import atomic_path

WEIGHTS_FORMAT = "regiongrasp-weights/1"


def save_weights(path: str | os.PathLike, state: dict[str, torch.Tensor], metadata: dict[str, str]) -> None:
    """Write a state dict as safetensors (atomically: temporary file + rename)."""
    from safetensors.torch import save_file

    path = Path(path)
    meta = {"format": WEIGHTS_FORMAT, "version": __version__, **{k: str(v) for k, v in metadata.items()}}
    tensors = {k: v.detach().contiguous().cpu() for k, v in state.items()}
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp), metadata=meta)


def load_weights(path: str | os.PathLike) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """Read safetensors weights and their metadata."""
    from safetensors import safe_open
    from safetensors.torch import load_file

    from regiongrasp_cli.inputs import regular_file_size

    path = Path(path)
    regular_file_size(path, "weights")
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = dict(f.metadata() or {})
        return load_file(str(path)), meta
    except Exception as exc:  # safetensors raises its own error types on bad files
        raise InputError(f"{path} is not a readable safetensors file ({exc})") from None


def state_mismatch(module: torch.nn.Module, state: dict[str, torch.Tensor]) -> str | None:
    """What keeps `state` from loading into `module`, naming the first tensor at fault (in the
    module's order; then tensors the module lacks), or None when it fits: a tensor missing,
    of another shape, of a kind that does not cast, or holding NaN or infinite values. A floating parameter takes any floating
    dtype (float16 bundles are cast up), never integers or booleans; any other tensor (an
    index buffer) must have its own dtype. `load_state_dict` would cast an int32 or bool
    tensor into a float parameter without a word."""
    expected = module.state_dict()
    problems = []
    for name, want in expected.items():
        got = state.get(name)
        if got is None:
            problems.append(f"tensor {name!r} is missing")
        elif not isinstance(got, torch.Tensor):
            problems.append(f"{name!r} is a {type(got).__name__}, not a tensor")
        elif tuple(got.shape) != tuple(want.shape):
            problems.append(f"tensor {name!r} is {tuple(got.shape)}, the model's is {tuple(want.shape)}")
        elif (got.is_floating_point() != want.is_floating_point()
              or (not want.is_floating_point() and got.dtype != want.dtype)):
            problems.append(f"tensor {name!r} is {str(got.dtype).removeprefix('torch.')}, "
                            f"the model's is {str(want.dtype).removeprefix('torch.')}")
        elif got.is_floating_point() and not bool(torch.isfinite(got).all()):
            problems.append(f"tensor {name!r} has NaN or infinite values")
    problems += [f"tensor {name!r} is not in the model" for name in state if name not in expected]
    if not problems:
        return None
    return problems[0] + (f"; {len(problems) - 1} more" if len(problems) > 1 else "")


def load_state_into(module: torch.nn.Module, state: dict[str, torch.Tensor], path: str | os.PathLike,
                    what: str) -> None:
    """`module.load_state_dict(state)` after `state_mismatch`: InputError '<path>: <what>
    (<the first mismatch>)' when it does not fit."""
    problem = state_mismatch(module, state)
    if problem is None:
        try:
            module.load_state_dict(state)
        except RuntimeError as exc:  # what state_mismatch does not foresee: its first specific line
            lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
            problem = lines[1] if len(lines) > 1 else lines[0] if lines else type(exc).__name__
    if problem is not None:
        raise InputError(f"{path}: {what} ({problem})")


def weights_label(path: str | os.PathLike, meta: dict[str, str]) -> str:
    """'<file name>:<step>': where loaded weights came from, as training metadata records it."""
    return f"{Path(path).name}:{meta.get('step', '?')}"


def load_o_enc_into(o_enc: torch.nn.Module, path: str | os.PathLike) -> str:
    """Load a pretrained O-Enc from a Point-MAE file (`encoder.*`, from `regiongrasp pretrain`)
    or trained RegionGrasp-CVAE weights (`o_enc.*`) into `o_enc`; returns `weights_label`."""
    state, meta = load_weights(path)
    prefix = "encoder." if any(k.startswith("encoder.") for k in state) else "o_enc."
    sub = {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}
    if not sub:
        raise InputError(f"{path} holds no O-Enc weights")
    load_state_into(o_enc, sub, path, "O-Enc weights do not match model.o_enc")
    return weights_label(path, meta)


def load_model_into(model: torch.nn.Module, path: str | os.PathLike) -> str:
    """Load whole-model weights (float16 bundles are cast up) into `model`; returns `weights_label`."""
    state, meta = load_weights(path)
    state = {k: v.float() if v.is_floating_point() else v for k, v in state.items()}
    load_state_into(model, state, path, "weights do not match this config's model")
    return weights_label(path, meta)


MODEL_CARD = "MODEL_CARD.md"  # beside bundled weights: "# Model card: `<file name>` (<card version>)"
# metadata -> what `describe_weights` calls it (a file may lack any of them)
_FACTS = {"holds": "holds", "hand_id": "hand", "step": "step", "dataset_hash": "dataset_hash",
          "trained": "trained", "version": "written_by", "stored_dtype": "stored_as"}


def model_card_version(path: str | os.PathLike) -> str | None:
    """The version of the model card beside `path` that names it ('v11'), else None."""
    import re

    card = Path(path).with_name(MODEL_CARD)
    try:
        first = card.read_text(encoding="utf-8").splitlines()[0]
    except (OSError, UnicodeDecodeError, IndexError):
        return None
    match = re.fullmatch(r"#\s*Model card:\s*`([^`]+)`\s*\(([^)]+)\)\s*", first)
    return match.group(2) if match and match.group(1) == Path(path).name else None


def describe_weights(path: str | os.PathLike) -> dict:
    """What a weights file says about itself, read from its metadata alone (no tensors): file,
    model card version, what it holds, hand, training step, training data (the dataset's hash),
    when it was trained (files that record it), the package version that wrote it, how it is
    stored; and its sha256 (what the model card quotes). InputError for an unreadable file."""
    import hashlib

    from safetensors import safe_open

    path = Path(path)
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = dict(f.metadata() or {})
    except Exception as exc:  # safetensors raises its own error types on bad files
        raise InputError(f"{path} is not a readable safetensors file ({exc})") from None
    facts = {"file": path.name, "path": str(path), "card": model_card_version(path)}
    facts.update({name: meta[key] for key, name in _FACTS.items() if key in meta})
    if "written_by" in facts:
        facts["written_by"] = f"regiongrasp {facts['written_by']}"
    facts["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    return facts
