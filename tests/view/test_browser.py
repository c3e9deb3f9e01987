"""The viewer as a person sees it: headless Chromium loads viewer.html, the scene comes up with
every grasp node and the region, no console errors, and screenshots are saved.

Needs Debian's `chromium` (/usr/bin/chromium, or REGIONGRASP_CHROMIUM); skipped without it.
Screenshots go to the test's tmp folder, or to REGIONGRASP_VIEW_SHOTS when that is set.
"""

import json
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from tests.view.browser import Browser, chromium_path
from tests.view.conftest import NUM_GRASPS

pytestmark = pytest.mark.skipif(chromium_path() is None, reason="headless Chromium not installed "
                                "(apt-get install chromium) - the viewer's browser test needs it")

READY = "window.regiongraspViewer && (window.regiongraspViewer.ready || window.regiongraspViewer.error) && 1"


def _shots_dir(tmp_path) -> Path:
    folder = Path(os.environ.get("REGIONGRASP_VIEW_SHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _shares(png: Path) -> tuple[float, float]:
    """(skin share, drawn share) of the 3D view's pixels (right of the 300 px panel)."""
    import matplotlib.image

    img = matplotlib.image.imread(png)[:, 300:, :3]
    skin = (img[..., 0] > img[..., 1] + 0.08) & (img[..., 1] > img[..., 2] + 0.05) & (img[..., 0] > 0.5)
    drawn = np.abs(img - 1.0).max(axis=-1) > 0.05
    return float(skin.mean()), float(drawn.mean())


def test_page_loads_in_headless_chromium(run_copy, run_scene, tmp_path):
    from regiongrasp_cli.view.html import write_viewer
    from regiongrasp_cli.view.serve import make_server

    page = write_viewer(run_copy, run_scene)
    shots = _shots_dir(tmp_path)
    with Browser(width=1280, height=800) as browser:
        browser.goto(page.resolve().as_uri())
        browser.wait_for(READY, timeout=30)
        state = browser.evaluate("JSON.parse(JSON.stringify(window.regiongraspViewer))")
        assert state["error"] is None, state["error"]
        assert state["webgl"] in (1, 2)
        assert state["graspNodes"] == NUM_GRASPS
        assert state["regionPoints"] == len(run_scene.region_ids)
        assert state["patchFaces"] == len(run_scene.patch_faces) > 0
        assert state["frames"] >= 1
        rows = browser.evaluate("document.querySelectorAll('#rg-metrics tr').length")
        assert rows == len(run_scene.grasps[0]["metrics"])
        assert browser.evaluate("document.querySelectorAll('#rg-list button').length") == NUM_GRASPS
        one = browser.screenshot(shots / "viewer_one.png")

        # Step to another grasp and overlay them all, as the keyboard and buttons do.
        browser.evaluate("window.regiongraspViewer.select(2); window.regiongraspViewer.setMode('all'); 1")
        browser.wait_for("window.regiongraspViewer.frames >= 2 && document.body.dataset.selected === '2'", timeout=30)
        title = browser.evaluate("document.getElementById('rg-metrics-title').textContent")
        assert title.startswith("Grasp 2")
        browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        overlay = browser.screenshot(shots / "viewer_all.png")

        # A mouse drag orbits and the wheel zooms (each redraws); the arrow key steps the grasp.
        frames = browser.evaluate("window.regiongraspViewer.frames")
        for kind, x in (("mousePressed", 800), ("mouseMoved", 860), ("mouseMoved", 920), ("mouseReleased", 920)):
            browser.call("Input.dispatchMouseEvent", type=kind, x=x, y=400, button="left",
                         buttons=0 if kind == "mouseReleased" else 1, clickCount=1)
        browser.call("Input.dispatchMouseEvent", type="mouseWheel", x=800, y=400, deltaX=0, deltaY=-200)
        browser.call("Input.dispatchKeyEvent", type="keyDown", key="ArrowRight", code="ArrowRight",
                     windowsVirtualKeyCode=39)
        browser.wait_for(f"window.regiongraspViewer.frames > {frames} && window.regiongraspViewer.selected === 3",
                         timeout=30)
        browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        moved = browser.screenshot(shots / "viewer_orbit.png")
        assert moved.read_bytes() != overlay.read_bytes()

        # The same page served by `view --serve`'s server, over http on the loopback.
        server = make_server(run_copy)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            browser.goto(f"http://127.0.0.1:{server.server_address[1]}/viewer.html")
            browser.wait_for("location.protocol === 'http:' && " + READY, timeout=30)
            assert browser.evaluate("window.regiongraspViewer.graspNodes") == NUM_GRASPS
        finally:
            server.shutdown()
            server.server_close()
        assert browser.errors() == []

    # The pictures show a hand (skin pixels), and overlaying draws more of the view.
    skin_one, drawn_one = _shares(one)
    skin_all, drawn_all = _shares(overlay)
    assert skin_one > 0.02 and skin_all > 0.01
    assert drawn_all > drawn_one + 0.02


def test_a_page_without_webgl_says_so(run_copy, run_scene):
    from regiongrasp_cli.view.html import write_viewer

    page = write_viewer(run_copy, run_scene)
    text = page.read_text().replace('canvas.getContext("webgl2", { antialias: true }) || canvas.getContext("webgl", { antialias: true })', "null")
    page.write_text(text)
    with Browser(width=800, height=600) as browser:
        browser.goto(page.resolve().as_uri())
        browser.wait_for(READY, timeout=30)
        error = browser.evaluate("window.regiongraspViewer.error")
        assert "no WebGL" in error
        # The metrics are still listed.
        assert browser.evaluate("document.querySelectorAll('#rg-metrics tr').length") == len(run_scene.grasps[0]["metrics"])
        assert browser.errors() == []


def test_a_point_cloud_run_shows_its_points(run_copy, tmp_path):
    from regiongrasp_cli.view.html import write_viewer

    doc = json.loads((run_copy / "grasps.json").read_text())  # what a point-cloud input leaves:
    doc["mesh"]["is_point_cloud"] = True  # grasps.json says so, and there is no object mesh
    (run_copy / "grasps.json").write_text(json.dumps(doc))
    (run_copy / "object.obj").unlink()
    page = write_viewer(run_copy)
    with Browser(width=900, height=600) as browser:
        browser.goto(page.resolve().as_uri())
        browser.wait_for(READY, timeout=30)
        state = browser.evaluate("JSON.parse(JSON.stringify(window.regiongraspViewer))")
        assert state["error"] is None and state["patchFaces"] == 0 and state["graspNodes"] == NUM_GRASPS
        browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        shot = browser.screenshot(_shots_dir(tmp_path) / "viewer_points.png")
        assert browser.errors() == []
    import matplotlib.image

    img = matplotlib.image.imread(shot)[:, 300:, :3]
    orange = (img[..., 0] > 0.7) & (img[..., 1] < 0.45) & (img[..., 2] < 0.3)
    assert orange.sum() > 50  # the region's points are drawn
