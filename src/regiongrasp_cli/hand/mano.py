"""The user's own MANO file (MANO_RIGHT.pkl), read without chumpy and without trusting the pickle.

MANO is a Python 2 pickle whose arrays are partly chumpy objects. `ManoUnpickler` resolves only
the globals that such a file needs -- numpy array and dtype reconstruction, scipy's csc/csr
sparse matrices (rebuilt from their arrays), chumpy's classes (mapped to `_ArrayStub`, which
keeps their state) and latin-1 byte decoding for protocol-2 pickles written by Python 3 --
and refuses every other global with InputError, so a pickle naming anything else (os.system,
builtins.eval, ...) is never executed. The result is converted once to the project's npz
layout under `resources.cache_dir() / "hands"` and read from there afterwards.
"""

from __future__ import annotations

import hashlib
import io
import os
import pickle
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand.skeleton import PARENTS

MANO_KEYS = ("v_template", "f", "J_regressor", "weights", "posedirs", "shapedirs", "kintree_table")


class _ArrayStub:
    """Stands in for a chumpy object: keeps the pickled state, exposes its array."""

    def __init__(self, *args, **kwargs) -> None:
        self.state = None

    def __setstate__(self, state) -> None:
        self.state = state

    def array(self) -> np.ndarray:
        state = self.state
        if isinstance(state, dict):
            for key in ("x", "r", "a"):
                if isinstance(state.get(key), np.ndarray):
                    return state[key]
            arrays = [v for v in state.values() if isinstance(v, np.ndarray)]
            if len(arrays) == 1:
                return arrays[0]
        if isinstance(state, np.ndarray):
            return state
        raise InputError("a chumpy object in the MANO file holds no single array")


class _SparseStub:
    """Stands in for a pickled scipy.sparse csc/csr matrix; rebuilt from its state."""

    kind = "csc"

    def __init__(self, *args, **kwargs) -> None:
        self.state = None

    def __setstate__(self, state) -> None:
        self.state = state

    def array(self) -> np.ndarray:
        import scipy.sparse as sp

        s = self.state if isinstance(self.state, dict) else {}
        try:
            shape = tuple(int(x) for x in (s.get("_shape") or s.get("shape")))
            cls = sp.csc_matrix if self.kind == "csc" else sp.csr_matrix
            return cls((s["data"], s["indices"], s["indptr"]), shape=shape).toarray()
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"cannot rebuild a sparse matrix in the MANO file: {exc}") from None


class _CsrStub(_SparseStub):
    kind = "csr"


def _numpy_globals() -> dict[tuple[str, str], object]:
    try:
        from numpy._core import multiarray  # numpy >= 2
    except ImportError:  # pragma: no cover - numpy 1.x
        from numpy.core import multiarray
    allowed: dict[tuple[str, str], object] = {}
    for mod in ("numpy.core.multiarray", "numpy._core.multiarray"):
        allowed[(mod, "_reconstruct")] = multiarray._reconstruct
        allowed[(mod, "scalar")] = multiarray.scalar
    allowed[("numpy", "ndarray")] = np.ndarray
    allowed[("numpy", "dtype")] = np.dtype
    return allowed


def _latin1_encode(text, encoding="latin1", errors="strict"):
    """`_codecs.encode` as Python 3 writes bytes into protocol-2 pickles, latin-1 only."""
    if encoding not in ("latin1", "latin-1") or not isinstance(text, str):
        raise InputError("refusing to load the MANO file: it encodes bytes in an unexpected way")
    return text.encode("latin1")


class ManoUnpickler(pickle.Unpickler):
    """An unpickler that resolves only array-holding globals; anything else -> InputError."""

    def find_class(self, module: str, name: str):
        import copyreg

        allowed = _numpy_globals()
        if (module, name) in allowed:
            return allowed[(module, name)]
        if module in ("copy_reg", "copyreg") and name == "_reconstructor":
            return copyreg._reconstructor
        if module in ("__builtin__", "builtins") and name in ("object", "set", "frozenset"):
            return {"object": object, "set": set, "frozenset": frozenset}[name]
        if module == "_codecs" and name == "encode":
            return _latin1_encode
        if module.startswith("scipy.sparse") and name in ("csc_matrix", "csr_matrix"):
            return _SparseStub if name == "csc_matrix" else _CsrStub
        if module == "chumpy" or module.startswith("chumpy."):
            return _ArrayStub
        raise InputError(f"refusing to load the MANO file: it names {module}.{name}, which is not an array type")


def read_mano_pickle(data: bytes) -> dict[str, np.ndarray]:
    """The MANO fields as numpy arrays (sparse J_regressor made dense)."""
    try:
        raw = ManoUnpickler(io.BytesIO(data), encoding="latin1").load()
    except InputError:
        raise
    except Exception as exc:  # a corrupt or non-pickle file
        raise InputError(f"cannot read the MANO file: {type(exc).__name__}: {exc}") from None
    if not isinstance(raw, dict):
        raise InputError(f"the MANO file holds a {type(raw).__name__}, expected a dict of arrays")
    out: dict[str, np.ndarray] = {}
    for key, value in raw.items():
        if isinstance(value, (_ArrayStub, _SparseStub)):
            value = value.array()
        if isinstance(value, np.ndarray):
            out[str(key)] = value
    missing = [k for k in MANO_KEYS if k not in out]
    if missing:
        raise InputError(f"the MANO file lacks {', '.join(missing)}")
    return out


def mano_core(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """MANO's fields -> the project's core arrays (checked against MANO's layout)."""
    v = np.asarray(fields["v_template"], dtype=np.float64)
    nv = v.shape[0]
    checks = {
        "v_template": (v.shape, (nv, 3)),
        "f": (fields["f"].shape[1:], (3,)),
        "J_regressor": (fields["J_regressor"].shape, (16, nv)),
        "weights": (fields["weights"].shape, (nv, 16)),
        "posedirs": (fields["posedirs"].shape, (nv, 3, 135)),
        "shapedirs": (fields["shapedirs"].shape[:2], (nv, 3)),
        "kintree_table": (fields["kintree_table"].shape, (2, 16)),
    }
    for key, (got, want) in checks.items():
        if tuple(got) != tuple(want):
            raise InputError(f"the MANO file's {key} has shape {tuple(got)}, expected {want}")
    parents = fields["kintree_table"][0].astype(np.int64)
    parents[0] = -1
    if tuple(parents.tolist()) != PARENTS:
        raise InputError(f"the MANO file's kinematic tree {parents.tolist()} is not MANO's")
    return dict(
        v_template=v.astype(np.float32),
        faces=np.asarray(fields["f"], dtype=np.int64),
        weights=np.asarray(fields["weights"], dtype=np.float32),
        j_regressor=np.asarray(fields["J_regressor"], dtype=np.float32),
        shapedirs=np.asarray(fields["shapedirs"], dtype=np.float32),
        posedirs=np.asarray(fields["posedirs"], dtype=np.float32),
        parents=parents,
    )


def convert_mano(data: bytes, hand_id: str, source: str):
    """MANO pickle bytes -> a HandAsset (vertex sets etc. from the same rules as the open hand)."""
    from regiongrasp_cli.hand import derive
    from regiongrasp_cli.hand.asset import HandAsset

    fields = read_mano_pickle(data)
    core = mano_core(fields)
    rest = fields.get("hands_mean")
    rest = None if rest is None or np.asarray(rest).size != 45 else np.asarray(rest, dtype=np.float64)
    arrays = derive.derive_fields(core, rest_pose=rest)
    return HandAsset.from_arrays(arrays, hand_id=hand_id, source=source)


def load_mano(path: str | os.PathLike):
    """The HandAsset of a user's MANO_RIGHT.pkl, converted once and cached (keyed by its sha256)."""
    from regiongrasp_cli import resources
    from regiongrasp_cli.hand.asset import read_asset, write_asset

    from regiongrasp_cli.inputs import regular_file_size

    path = Path(path).expanduser()
    regular_file_size(path, "MANO model")
    data = path.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    hand_id = f"mano-{digest[:8]}"
    cached = resources.cache_dir() / "hands" / f"{hand_id}.npz"
    if cached.is_file():
        try:
            return read_asset(cached)
        except InputError:
            pass  # a stale or damaged cache entry: convert again
    asset = convert_mano(data, hand_id, source=f"MANO model {path.name} (user-supplied; MANO licence, not redistributed)")
    write_asset(asset, cached)
    return asset
