"""Snapshot the examples' outputs and compare two snapshots (timings aside).

A refactor that should not change behaviour is checked by writing a snapshot before and after:

    python tests/tools/examples_snapshot.py write /tmp/before      # on the old commit
    python tests/tools/examples_snapshot.py write /tmp/after       # on the new one
    python tests/tools/examples_snapshot.py compare /tmp/before /tmp/after

`write` runs the README's generate examples (the three example meshes at their centres, the
default quick report; the mug with the full report and with --refine; a contact sheet) and
stores every output file; `compare` prints each file that differs once timings and the
absolute paths of the runs are masked, and exits 1 if any does.
"""

from __future__ import annotations

import filecmp
import json
import re
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
RUNS = {
    "mug": ["mug.obj", "--center", "0,-0.04,0.045"],
    "bottle": ["bottle.obj", "--center", "0.034,0,0.08"],
    "box": ["box.obj", "--center", "0.0175,0,0.06"],
    "mug-full": ["mug.obj", "--center", "0,-0.04,0.045", "-n", "6", "--metrics", "full"],
    "mug-refine": ["mug.obj", "--center", "0,-0.04,0.045", "-n", "3", "--refine"],
}
TIMING_KEYS = {"timing_s", "timings", "seconds_per_grasp", "seconds", "elapsed_s"}
# report.md / viewer.html lines that carry timings
EXAMPLES_PATH = re.compile(r"/[^\s\"']*/examples/")
TIMING_LINE = re.compile(r"(seconds|timing|[0-9.]+ ?s\b|s/grasp|ms\b)", re.IGNORECASE)


def _write(dest: Path) -> None:
    dest.mkdir(parents=True, exist_ok=False)
    for name, args in RUNS.items():
        mesh, *rest = args
        cmd = ["regiongrasp", "generate", str(EXAMPLES / mesh), *rest, "-o", str(dest / name)]
        subprocess.run(cmd, check=True, cwd=dest)
    subprocess.run(["regiongrasp", "render", str(dest / "mug"), "-o", str(dest / "mug-sheet.png")], check=True, cwd=dest)
    subprocess.run(["regiongrasp", "region", str(EXAMPLES / "mug.obj"), "--center", "0,-0.04,0.045",
                    "-o", str(dest / "mug-region.ply"), "--json"], check=True, cwd=dest,
                   stdout=open(dest / "mug-region.json", "w"))


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _masked(path: Path, root: Path) -> str:
    """The file's text with the snapshot's own folder and the checkout's examples path masked."""
    return EXAMPLES_PATH.sub("EXAMPLES/", path.read_text().replace(str(root), "ROOT"))


def _normalised(path: Path, root: Path):
    if path.suffix == ".json":
        return _strip(json.loads(_masked(path, root)))
    if path.suffix in (".md", ".html"):
        lines, in_timing_section = [], False
        for line in _masked(path, root).splitlines():
            if line.startswith("#"):
                in_timing_section = bool(re.match(r"#+ time", line, re.IGNORECASE))
            if not in_timing_section and not TIMING_LINE.search(line):
                lines.append(line)
        return lines
    return None


def _compare(a: Path, b: Path) -> int:
    fa = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    fb = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    bad = [f"only in {a}: {p}" for p in sorted(fa - fb)] + [f"only in {b}: {p}" for p in sorted(fb - fa)]
    for rel in sorted(fa & fb):
        na, nb = _normalised(a / rel, a), _normalised(b / rel, b)
        same = na == nb if na is not None else filecmp.cmp(a / rel, b / rel, shallow=False)
        if not same:
            bad.append(f"differs: {rel}")
    print("\n".join(bad) if bad else f"same: {len(fa)} files")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "write":
        _write(Path(argv[1]).resolve())
        return 0
    if len(argv) == 3 and argv[0] == "compare":
        return _compare(Path(argv[1]).resolve(), Path(argv[2]).resolve())
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
