import base64
import json
import re

import numpy as np

from regiongrasp_cli.view.html import quantise, viewer_html, write_viewer
from regiongrasp_cli.view.scene import load_view_scene
from tests.view.conftest import NUM_GRASPS
from tests.view.folder import make_grasp_set


def _payload(page: str) -> dict:
    block = re.search(r'<script type="application/json" id="rg-data">(.*?)</script>', page, re.S).group(1)
    return json.loads(block)


def _positions(b64: str, box: dict) -> np.ndarray:
    q = np.frombuffer(base64.b64decode(b64), dtype="<u2").reshape(-1, 3)
    return np.asarray(box["min"]) + q * np.asarray(box["step"])


def test_page_is_written_atomically_and_self_contained(run_copy):
    page = write_viewer(run_copy)
    assert page == run_copy / "viewer.html"
    text = page.read_text()
    assert not [p.name for p in run_copy.iterdir() if p.name.startswith(".")]  # no temp file left
    # Nothing to fetch: no external scripts, styles, images or fetch() calls.
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=\"(?!data:)", text)
    assert "http://" not in text and "https://" not in text and "fetch(" not in text
    assert text.count("<script") == 2  # the data block and the viewer code, both inline
    write_viewer(run_copy)  # refreshing an existing page works
    assert page.read_text() == text


def test_payload_round_trips_the_meshes(run_scene):
    data = _payload(viewer_html(run_scene))
    box = data["box"]
    assert len(data["hands"]["vertices"]) == NUM_GRASPS == len(data["grasps"])
    step = np.asarray(box["step"])
    for i in (0, NUM_GRASPS - 1):
        hand = _positions(data["hands"]["vertices"][i], box)
        assert np.abs(hand - run_scene.hand_vertices[i]).max() <= step.max()
    faces = np.frombuffer(base64.b64decode(data["hands"]["faces"]), dtype="<u2").reshape(-1, 3)
    np.testing.assert_array_equal(faces, run_scene.hand_faces)
    labels = np.frombuffer(base64.b64decode(data["points"]["region"]), dtype=np.uint8)
    assert labels.sum() == len(run_scene.region_ids) and labels[run_scene.region_ids].all()
    assert data["object"]["numFaces"] == len(run_scene.object_faces)
    assert data["grasps"][0]["metrics"] == run_scene.grasps[0]["metrics"]
    assert step.max() < 1e-5  # quantisation finer than 10 micrometres for this 20 cm scene


def test_quantise_clips_to_the_box():
    q = quantise(np.array([[-1.0, 0.5, 2.0]]), np.zeros(3), np.full(3, 1 / 65535))
    np.testing.assert_array_equal(q, [[0, 32768, 65535]])


def test_odd_metrics_are_safe_in_the_page(run_copy):
    doc = json.loads((run_copy / "grasps.json").read_text())
    doc["grasps"][0]["metrics"] = {"nan_value": float("nan"), "</script><b>x": 1, "nested": {"a": [1, 2]}}
    (run_copy / "grasps.json").write_text(json.dumps(doc))  # json writes NaN as a bare token
    text = viewer_html(load_view_scene(run_copy))
    assert "</script><b>" not in text
    metrics = _payload(text)["grasps"][0]["metrics"]
    assert metrics["nan_value"] is None and metrics["</script><b>x"] == 1 and metrics["nested"] == {"a": [1, 2]}


def test_twenty_hands_keep_the_page_small(tmp_path):
    from regiongrasp_cli.rundir.write import write_run

    folder = write_run(make_grasp_set(k=20).run_content(), tmp_path / "run20")
    size = write_viewer(folder).stat().st_size
    assert size < 1_000_000, f"viewer.html is {size} bytes for 20 hands"
