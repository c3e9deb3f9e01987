"""Median times of the viewer page and the contact sheet for a 20-grasp mug run.

    PYTHONPATH=src:. python tests/benchmarks/bench_view.py
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path


def _median(fn, runs: int = 3) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    from regiongrasp_cli.view.html import write_viewer
    from regiongrasp_cli.view.render import render_scene
    from regiongrasp_cli.view.scene import load_view_scene
    from tests.view.folder import make_output_folder

    with tempfile.TemporaryDirectory() as tmp:
        folder = make_output_folder(Path(tmp) / "run", k=20)
        scene = load_view_scene(folder)
        print(f"load_view_scene (patch {len(scene.patch_faces)} faces): {_median(lambda: load_view_scene(folder)):.2f} s")
        print(f"write_viewer: {_median(lambda: write_viewer(folder, scene)):.2f} s, "
              f"{(folder / 'viewer.html').stat().st_size / 1e3:.0f} kB")
        print(f"render 20 tiles of 320 px: {_median(lambda: render_scene(scene, folder / 'sheet.png')):.2f} s, "
              f"{(folder / 'sheet.png').stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
