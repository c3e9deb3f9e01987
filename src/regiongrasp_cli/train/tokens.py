"""The frozen O-Enc of `train.freeze_o_enc`: where it comes from when no file is named, and its
tokens cached per object (and per rotation of a `train.rotation_bank`).

Shapes: K objects, Q rotations per object, G patches, S patch size, C O-Enc width.
"""

from __future__ import annotations

import torch

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.model.cvae import RegionGraspCVAE
from regiongrasp_cli.model.weights import load_o_enc_into
from regiongrasp_cli.train.dataset import ObjectTable

CHUNK = 32  # objects encoded at once
MAX_WIDTH = 4096  # the largest token width a cached bank may declare


def load_bundled_o_enc(model: RegionGraspCVAE) -> str:
    """A frozen O-Enc with no train.o_enc_init / train.init: the pretrained O-Enc inside the
    bundled weights; refused (one line) when they are missing or do not fit model.o_enc."""
    from regiongrasp_cli.resources import default_weights_path

    try:
        return load_o_enc_into(model.o_enc, default_weights_path())
    except InputError as exc:
        raise InputError(f"train.freeze_o_enc = true needs a pretrained O-Enc and the bundled one cannot serve "
                         f"({exc}); set train.o_enc_init=PATH (from regiongrasp pretrain) or "
                         f"train.freeze_o_enc=false") from None


@torch.no_grad()
def cached_tokens(model: RegionGraspCVAE, objects: ObjectTable, device: torch.device,
                  rotations: torch.Tensor | None = None) -> torch.Tensor:
    """O-Enc tokens of every object as stored, (K, G, C), or of every rotated copy when
    `rotations` (K, Q, 3, 3) is given, (K, Q, G, C). O-Enc is put in eval mode. The rotated
    copies' tokens (minutes for a large dataset) are kept in the user cache
    (`resources.cache_dir()/tokens/`), keyed by the O-Enc's weights, the objects and the
    rotations, so a resumed run or a later stage with the same frozen O-Enc reads them back."""
    model.o_enc.eval()
    if rotations is None:
        return _encode(model, objects.neighborhoods, objects.centers, device)
    key = _bank_key(model, objects, rotations)
    tokens = _load_bank(key, (rotations.shape[0], rotations.shape[1], objects.centers.shape[1]))
    if tokens is None:
        tokens = _encode_bank(model, objects, device, rotations).cpu()
        _save_bank(key, tokens)
    return tokens.to(device)


def _encode_bank(model: RegionGraspCVAE, objects: ObjectTable, device: torch.device,
                 rotations: torch.Tensor) -> torch.Tensor:
    k, q = rotations.shape[:2]
    rot = rotations.reshape(k * q, 3, 3)
    obj = torch.arange(k * q) // q  # copy i is object i // Q turned by rot[i]
    out = []
    for i in range(0, k * q, CHUNK):
        r, o = rot[i : i + CHUNK], obj[i : i + CHUNK]
        out.append(_encode(model, torch.einsum("bij,bgsj->bgsi", r, objects.neighborhoods[o]),
                           objects.centers[o] @ r.transpose(1, 2), device))
    tokens = torch.cat(out)
    return tokens.reshape(k, q, *tokens.shape[1:])


def _encode(model: RegionGraspCVAE, neighborhoods: torch.Tensor, centers: torch.Tensor, device: torch.device) -> torch.Tensor:
    """(B, G, S, 3), (B, G, 3) -> (B, G, C), CHUNK objects at a time."""
    out = [model.object_tokens(neighborhoods[i : i + CHUNK].to(device), centers[i : i + CHUNK].to(device))
           for i in range(0, len(centers), CHUNK)]
    return torch.cat(out)


def _bank_key(model: RegionGraspCVAE, objects: ObjectTable, rotations: torch.Tensor) -> str:
    import hashlib

    h = hashlib.sha256(b"o-enc-bank/1")
    for name, t in sorted(model.o_enc.state_dict().items()):
        h.update(name.encode())
        h.update(t.detach().to("cpu", torch.float32).contiguous().numpy().tobytes())
    for t in (objects.neighborhoods, objects.centers, rotations):
        h.update(str(tuple(t.shape)).encode())
        h.update(t.detach().to("cpu", torch.float32).contiguous().numpy().tobytes())
    return h.hexdigest()[:32]


def _bank_path(key: str):
    from regiongrasp_cli.resources import cache_dir

    return cache_dir() / "tokens" / f"{key}.npy"


def _load_bank(key: str, shape: tuple[int, int, int]) -> torch.Tensor | None:
    """The cached (K, Q, G, C) float32 tokens, or None; the .npy header is checked against
    (K, Q, G) first, so nothing of another size is allocated."""
    import numpy as np
    from numpy.lib import format as npy

    try:
        path = _bank_path(key)
        if not path.is_file():
            return None
        with open(path, "rb") as f:
            version = npy.read_magic(f)
            read = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
            stored, fortran, dtype = read(f)
            if (len(stored) != 4 or tuple(stored[:3]) != tuple(shape) or not 0 < stored[3] <= MAX_WIDTH
                    or fortran or dtype != np.float32):
                return None
            f.seek(0)
            return torch.from_numpy(npy.read_array(f, allow_pickle=False))
    except (OSError, ValueError, InputError):
        return None  # a damaged or unreachable cache is rebuilt


def _save_bank(key: str, tokens: torch.Tensor) -> None:
    import numpy as np

    from regiongrasp_cli.outputs import atomic_path

    try:
        path = _bank_path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path, suffix=".npy") as tmp:
            np.save(tmp, tokens.numpy(), allow_pickle=False)
    except (OSError, InputError):
        pass  # a cache that cannot be written only costs time
