"""Input files a user names: each is checked to be a regular file before it is opened.

A directory, FIFO, device, socket or symlink loop given where a file is expected gets one
line naming what it is (a FIFO would otherwise block a reader forever), and a missing file
"not found"; `what` names the role in the message ("mesh", "--weights", "parameters").
Every JSON file the tool reads back (grasps.json, report.json, manifest.json) is parsed by
`read_json`, which bounds its nesting.
"""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import MAX_JSON_DEPTH, json_depth


def regular_file_size(path: str | os.PathLike, what: str) -> int:
    """The size in bytes of `path` if it is a regular file (after symlinks); else InputError
    naming `what` and what the path is."""
    path = Path(path)
    try:
        info = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(f"{what} path is a symlink loop: {path}") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise InputError(f"{what} file not found: {path}") from None
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"{what} path is a directory, not a file: {path}")
    kind = file_kind(info.st_mode)
    if kind is not None:
        raise InputError(f"{what} path is {kind}, not a regular file: {path}")
    return info.st_size


def file_kind(mode: int) -> str | None:
    """What a stat mode is when it is not a regular file ("a directory", "a FIFO", ...); None
    for a regular file."""
    if stat.S_ISREG(mode):
        return None
    return ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
            else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "not a regular file")


def read_json(path: str | os.PathLike):
    """The parsed content of the JSON file at `path`, nested at most MAX_JSON_DEPTH levels;
    one-line InputError naming the file when it cannot be read, is not JSON, or is nested
    deeper (json.loads recurses once per level, so a deep file is a RecursionError there)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
        json_depth(doc)
    except (OSError, ValueError) as exc:  # ValueError: a JSON or UTF-8 decoding error
        raise InputError(f"{path} is not readable JSON: {exc}") from None
    except (RecursionError, InputError):
        raise InputError(f"{path} is nested deeper than {MAX_JSON_DEPTH} levels: not a {path.name} "
                         "this tool wrote") from None
    return doc
