"""Read a plain triangle OBJ with numpy alone (no trimesh import: about 0.4 s of start-up).

"Plain" means: `v x y z` lines (three coordinates, no colours), `f a b c` triangles with
positive 1-based indices (optionally `a/t/n`, `a//n`; only the vertex index is used), and
otherwise only comments, blank lines, `vn`/`vt` lines, smoothing groups (`s`) and at most one
`o` name. That is what most exporters write for one object, and what generate writes as
object.obj. Anything else (indented lines, polygons, negative indices, groups, materials, several objects,
line elements) returns None and `mesh.load` reads the file with trimesh, as before.

For a plain file the result equals trimesh's `load(process=False, maintain_order=True)`:
the vertices in file order, the faces as written (tests/mesh/test_obj.py checks this).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

_IGNORED = {"#", "vn", "vt", "s"}
_SLASH_SUFFIX = re.compile(r"/[^\s]*")


def read_plain_obj(path: str | Path) -> tuple[np.ndarray, np.ndarray] | None:
    """((V, 3) float64 vertices, (F, 3) int64 0-based faces) of a plain OBJ, else None."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError):
        return None  # trimesh reads it (or names the problem)
    vertex_lines, face_lines, names = [], [], 0
    for line in text.splitlines():
        body = line.rstrip()
        if not body:
            continue
        if body[0].isspace():
            return None  # indented lines: trimesh's reading of them applies
        key = body.split(None, 1)[0]
        if key == "v":
            vertex_lines.append(body[2:])
        elif key == "f":
            face_lines.append(body[2:])
        elif key == "o":
            names += 1
        elif key not in _IGNORED and not key.startswith("#"):
            return None
    if names > 1 or not vertex_lines or not face_lines:
        return None
    vertices = _numbers(vertex_lines, float)
    faces = _numbers([_SLASH_SUFFIX.sub("", f) for f in face_lines], int)
    if vertices is None or faces is None:
        return None
    faces = faces - 1
    if faces.min() < 0 or faces.max() >= len(vertices):
        return None  # negative (relative) or missing indices: trimesh's rules apply
    return vertices, faces


def _numbers(lines: list[str], kind) -> np.ndarray | None:
    """(L, 3) array of `lines` that each hold exactly three numbers of `kind`, else None."""
    tokens = " ".join(lines).split()
    if len(tokens) != 3 * len(lines) or any(len(line.split()) != 3 for line in lines):
        return None
    try:
        values = np.array(tokens, dtype=np.float64 if kind is float else np.int64)
    except ValueError:
        return None
    return values.reshape(len(lines), 3)
