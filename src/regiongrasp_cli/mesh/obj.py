"""Read and write plain triangle OBJ text with numpy alone (no trimesh import: about 0.4 s
of start-up). Writing: `obj_text` (what run folders and the object cache hold).

"Plain" means: `v x y z` lines (three coordinates, no colours), `f a b c` triangles with
positive 1-based indices (optionally `a/t/n`, `a//n`; only the vertex index is used), and
otherwise only comments, blank lines, `vn`/`vt` lines, smoothing groups (`s`) and at most one
`o` name. That is what most exporters write for one object, and what generate writes as
object.obj. Anything else (indented lines, polygons, groups, materials, several objects, line
elements) returns None and `mesh.load` reads the file with trimesh.

Before either reader sees it, the file is decoded here (`read_obj_text`: UTF-8 with or without
a byte-order mark, UTF-16 with one, else Latin-1, which maps every byte) and negative
(relative) face indices are made absolute (`resolve_relative_indices`, the OBJ rule: -1 is the
last vertex defined before the face), which trimesh's reader gets wrong.

For a plain file the result equals trimesh's `load(process=False, maintain_order=True)`:
the vertices in file order, the faces as written (tests/mesh/test_obj.py checks this).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

_IGNORED = {"#", "vn", "vt", "s"}
_SLASH_SUFFIX = re.compile(r"/[^\s]*")
_INDENTED = re.compile(r"^[ \t]+\S", re.M)
_KEY = re.compile(r"^(\S+)", re.M)
_VERTEX_LINE = re.compile(r"^v[ \t]([^\r\n]*)", re.M)
_FACE_LINE = re.compile(r"^f[ \t]([^\r\n]*)", re.M)


def read_obj_text(path: str | Path) -> str:
    """The text of an OBJ file in any of the encodings exporters write (see module docstring)."""
    data = Path(path).read_bytes()
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return data.decode("utf-16")
        except UnicodeDecodeError:
            pass
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


_RELATIVE_FACE = re.compile(r"^\s*[fl]\s[^\n]*-", re.MULTILINE)


def resolve_relative_indices(text: str) -> str:
    """`text` with every negative index of `f`/`l` lines replaced by its absolute 1-based index."""
    if not _RELATIVE_FACE.search(text):
        return text
    lines = text.splitlines(keepends=True)
    seen = {"v": 0, "vt": 0, "vn": 0}
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        key = stripped.split(None, 1)[0] if stripped.strip() else ""
        if key in seen:
            seen[key] += 1
        elif key in ("f", "l") and "-" in line:
            lines[i] = line[: len(line) - len(stripped)] + key + _resolve_face_line(stripped[len(key):], seen)
    return "".join(lines)


def _resolve_face_line(body: str, seen: dict[str, int]) -> str:
    kinds = ("v", "vt", "vn")

    def corner(token: str) -> str:
        parts = token.split("/")
        out = []
        for kind, part in zip(kinds, parts):
            if part.startswith("-") and part[1:].isdigit():
                part = str(seen[kind] + 1 - int(part[1:]))
            out.append(part)
        return "/".join(out)

    ending = body[len(body.rstrip("\r\n")):]
    return " " + " ".join(corner(t) for t in body.split()) + ending


def read_plain_obj(path: str | Path) -> tuple[np.ndarray, np.ndarray] | None:
    """((V, 3) float64 vertices, (F, 3) int64 0-based faces) of a plain OBJ, else None."""
    try:
        text = resolve_relative_indices(read_obj_text(path))
    except OSError:
        return None  # trimesh reads it (or names the problem)
    return parse_plain_obj(text)


def parse_plain_obj(text: str) -> tuple[np.ndarray, np.ndarray] | None:
    """`read_plain_obj` of an OBJ file's decoded text.

    Lines are classified by regular expressions over the whole text and the numbers parsed by
    numpy's C reader (`np.loadtxt`), with no Python string per number: a 2M-face object.obj
    read alone peaked at 530 MB against 932 MB with token lists."""
    from collections import Counter

    if _INDENTED.search(text):
        return None  # indented lines: trimesh's reading of them applies
    keys = Counter(_KEY.findall(text))
    if any(k not in _IGNORED and k not in ("v", "f", "o") and not k.startswith("#") for k in keys):
        return None
    if keys["o"] > 1 or not keys["v"] or not keys["f"]:
        return None
    vertex_lines, face_lines = _VERTEX_LINE.findall(text), _FACE_LINE.findall(text)
    if len(vertex_lines) != keys["v"] or len(face_lines) != keys["f"]:
        return None  # a bare `v` or `f`, or one not followed by a blank
    if any("/" in line for line in face_lines):
        face_lines = _SLASH_SUFFIX.sub("", "\n".join(face_lines)).split("\n")
    vertices = _numbers(vertex_lines, np.float64)
    faces = _numbers(face_lines, np.int64)
    if vertices is None or faces is None:
        return None
    faces = faces - 1
    if faces.min() < 0 or faces.max() >= len(vertices):
        return None  # missing vertices: mesh.load names the problem
    return vertices, faces


def _numbers(lines: list[str], dtype) -> np.ndarray | None:
    """(L, 3) array of `lines` that each hold exactly three numbers of `dtype`, else None."""
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty row warns; the shape check refuses it
            values = np.loadtxt(lines, dtype=dtype, comments=None, ndmin=2)
    except ValueError:
        return None
    if values.shape != (len(lines), 3):
        return None
    return values


def _rows(fmt: str, values: np.ndarray, chunk: int = 65536) -> str:
    """`fmt` (one row, ending in a newline) applied to every row of (R, C) values, formatted
    a chunk at a time by one %-operation each (no Python loop per row: 1M-vertex meshes)."""
    parts = []
    for start in range(0, len(values), chunk):
        block = values[start:start + chunk]
        parts.append((fmt * len(block)) % tuple(block.ravel().tolist()))
    return "".join(parts)


def face_rows(faces: np.ndarray) -> str:
    """The `f` lines of (F, 3) 0-based faces (written 1-based)."""
    return _rows("f %d %d %d\n", np.asarray(faces, dtype=np.int64) + 1)


def obj_text(vertices: np.ndarray, faces: np.ndarray, name: str, rows_of_faces: str | None = None) -> str:
    """OBJ text of one mesh, named `name`: vertices (V, 3) at float32's precision, or float64's
    for positions far from their origin (`outputs.obj_float_format`); `rows_of_faces` =
    `face_rows(faces)` when the caller has it (every hand of a run shares its faces). What
    `parse_plain_obj` reads back."""
    from regiongrasp_cli.outputs import obj_float_format

    head = f"# {name}, written by regiongrasp\no {name}\n"
    number = obj_float_format(vertices)
    return (head + _rows(f"v {number} {number} {number}\n", np.asarray(vertices, dtype=np.float64))
            + (face_rows(faces) if rows_of_faces is None else rows_of_faces))
