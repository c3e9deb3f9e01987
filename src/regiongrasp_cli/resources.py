"""Where bundled and user-supplied files are found: hand assets, model weights, the cache."""

from __future__ import annotations

import os
from pathlib import Path

from regiongrasp_cli.errors import InputError

PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_WEIGHTS = "regiongrasp-open-cpu.safetensors"


def cache_dir() -> Path:
    """The user cache folder (REGIONGRASP_CACHE, else XDG_CACHE_HOME/regiongrasp, else
    ~/.cache/regiongrasp). InputError naming the variable when the path, or a folder on the
    way to it, is a file: the cache could never be made there."""
    env = os.environ.get("REGIONGRASP_CACHE")
    if env:
        path, source = Path(env).expanduser(), f"REGIONGRASP_CACHE={env}"
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = xdg or os.path.join(os.path.expanduser("~"), ".cache")
        path = Path(base) / "regiongrasp"
        source = f"XDG_CACHE_HOME={xdg}" if xdg else f"the cache folder {path}"
    _check_folder_path(path, source)
    return path


def _check_folder_path(path: Path, source: str) -> None:
    """InputError if `path` or its nearest existing parent is something other than a folder."""
    probe = path
    while True:
        try:
            is_dir = probe.is_dir()
            exists = is_dir or probe.exists()
        except OSError:  # unreadable on the way: the writers report it when they try
            return
        if exists:
            if not is_dir:
                where = "is a file" if probe == path else f"cannot hold a folder: {probe} is a file"
                raise InputError(f"{source}: {where}, not a folder; point it at a folder (or unset it)")
            return
        if probe.parent == probe:
            return
        probe = probe.parent


def weights_dirs() -> list[Path]:
    """Folders searched for bundled weights: the package's own, then a source checkout's `weights/`."""
    dirs = [PACKAGE_DIR / "weights", PACKAGE_DIR.parent.parent / "weights"]
    return [d for d in dirs if d.is_dir()]


def weights_files() -> list[str]:
    """Names of the safetensors weight files found in the weights folders."""
    return sorted(weights_paths())


def weights_paths() -> dict[str, Path]:
    """{file name: path} of the safetensors weight files, the first folder's where two hold one name."""
    found: dict[str, Path] = {}
    for folder in weights_dirs():
        for path in sorted(folder.glob("*.safetensors")):
            found.setdefault(path.name, path)
    return dict(sorted(found.items()))


def default_weights_path() -> Path:
    """The bundled weights file (package folder, else a source checkout's `weights/`)."""
    for folder in weights_dirs():
        candidate = folder / DEFAULT_WEIGHTS
        if candidate.is_file():
            return candidate
    raise InputError(f"no bundled weights ({DEFAULT_WEIGHTS}) found in this installation; pass --weights PATH")


def hand_models() -> dict[str, str]:
    """Hand models available here: the bundled open hand and a user's MANO file if configured."""
    found: dict[str, str] = {}
    asset = PACKAGE_DIR / "hand" / "assets" / "open_hand.npz"
    found["open"] = str(asset) if asset.is_file() else "missing (rebuild with the hand build script)"
    mano = os.environ.get("REGIONGRASP_MANO_MODEL")
    found["mano"] = mano if mano else "not configured (set REGIONGRASP_MANO_MODEL or pass --mano-model)"
    return found
