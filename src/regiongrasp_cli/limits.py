"""Bounds on every size a user controls, checked before any work, with a message naming the limit.

Each is far above what a run needs and below what this kind of machine (2 cores, 24 GiB)
survives: `-n 100000` took 13 GB and `--threads 100000` crashed torch before these existed.
"""

from __future__ import annotations

import math

from regiongrasp_cli.errors import InputError

MAX_GRASPS = 10_000          # -n per mesh and region
MAX_DECODED = 100_000        # -n x --oversample latent samples decoded for one region
MAX_REDRAWN = 16_384         # the screen's further rounds stop before a region's draws pass this (150 MB of hands)
MAX_THREADS = 256            # --threads
MAX_SEED = 2**32 - 1         # --seed (numpy's and torch's generators take 32-bit seeds)
MAX_POINTS = 100_000         # --num-points of a resampled cloud
MAX_TILE_PX = 2_000          # render --tile-px
MAX_SHEET_SIDE_PX = 65_535   # a contact sheet's width or height (what PNG readers take)
MAX_SHEET_PIXELS = 128_000_000  # a contact sheet's pixels: a 512 MB RGBA canvas
MAX_JSON_DEPTH = 64          # nesting of a JSON file the tool reads back
MAX_NPZ_ARRAY_BYTES = 2**30  # one array of an npz file, inflated (10,000 grasps' float64 hands: 0.4 GiB)
MAX_NPZ_BYTES = 4 * 2**30    # all arrays of one npz file together, inflated


def check_count(value: int, name: str, limit: int, minimum: int = 1) -> int:
    """`value` if minimum <= value <= limit, else InputError naming `name` and the bounds."""
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= limit:
        raise InputError(f"{name} must be {minimum}..{limit}, got {value}")
    return value


def check_seed(seed: int, name: str = "--seed") -> int:
    return check_count(seed, name, MAX_SEED, minimum=0)


def check_threads(threads: int | None, name: str = "--threads") -> int | None:
    return None if threads is None else check_count(threads, name, MAX_THREADS)


def check_decoded(num_grasps: int, oversample: int) -> None:
    """-n and --oversample together: at most MAX_DECODED latent samples for one region."""
    check_count(num_grasps, "-n/--num-grasps", MAX_GRASPS)
    if num_grasps * oversample > MAX_DECODED:
        raise InputError(f"-n {num_grasps} x --oversample {oversample} is {num_grasps * oversample} samples "
                         f"to decode; the limit is {MAX_DECODED}")


def finite(value: float, name: str) -> float:
    if not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value}")
    return value


def json_depth(data, limit: int = MAX_JSON_DEPTH) -> int:
    """The nesting depth of parsed JSON `data`, without recursion; InputError past `limit`."""
    depth, stack = 0, [(data, 1)]
    while stack:
        node, level = stack.pop()
        children = node.values() if isinstance(node, dict) else node if isinstance(node, list) else None
        if children is None:
            continue  # a number or string: no level of its own
        if level > limit:
            raise InputError(f"JSON nested deeper than {limit} levels")
        depth = max(depth, level)
        stack.extend((v, level + 1) for v in children)
    return depth


def check_npz(path, array_limit: int | None = None, total_limit: int | None = None) -> None:
    """InputError unless each array of the npz file at `path` inflates to at most `array_limit`
    bytes (default MAX_NPZ_ARRAY_BYTES) and all together to `total_limit` (MAX_NPZ_BYTES),
    judged before anything is inflated: from the zip directory's sizes (zipfile never inflates
    a member past its listed size) and each array's .npy header (numpy allocates the shape it
    declares). A zip bomb is one line, not a swapping machine. Every reader of an npz calls
    this before np.load; a file that is no zip at all is left for np.load to report."""
    import zipfile

    import numpy as np

    array_limit = MAX_NPZ_ARRAY_BYTES if array_limit is None else array_limit
    total_limit = MAX_NPZ_BYTES if total_limit is None else total_limit
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile, ValueError, EOFError):
        return
    with archive:
        total = 0
        for info in archive.infolist():
            name = info.filename.removesuffix(".npy")
            size = max(info.file_size, _npy_nbytes(archive, info, np) or 0)
            total += size
            if size > array_limit:
                raise InputError(f"{path}: array {name[:60]!r} would inflate to {size / 2**20:.0f} MiB; "
                                 f"the limit is {array_limit / 2**20:.0f} MiB")
            if total > total_limit:
                raise InputError(f"{path}: its arrays would inflate to more than {total_limit / 2**20:.0f} MiB, "
                                 "the limit")


def _npy_nbytes(archive, info, np) -> int | None:
    """The bytes the .npy member's header declares (shape x item size), or None if unreadable."""
    try:
        with archive.open(info) as f:
            version = np.lib.format.read_magic(f)
            read = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}.get(version)
            if read is None:
                return None
            shape, _, dtype = read(f)
    except Exception:  # not an .npy member, or a broken one: np.load says so
        return None
    return math.prod(shape) * dtype.itemsize
