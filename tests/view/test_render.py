"""The contact sheet on a known scene: a 10 cm box with its region on the +x face, one hand box."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

pytest.importorskip("matplotlib")

from regiongrasp_cli.errors import InputError  # noqa: E402
from regiongrasp_cli.view import render as R  # noqa: E402
from regiongrasp_cli.view.scene import ViewScene, region_patch  # noqa: E402

TILE = 200


def _box_scene() -> ViewScene:
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    points, face_ids = trimesh.sample.sample_surface_even(box, 2048, seed=0)
    normals = box.face_normals[face_ids]
    in_region = (points[:, 0] > 0.0499) & (np.abs(points[:, 1]) < 0.025) & (np.abs(points[:, 2]) < 0.025)
    pv, pf, pw, ps = region_patch(np.asarray(box.vertices), np.asarray(box.faces), points, in_region, normals)
    hand = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    hand_vertices = (np.asarray(hand.vertices) + (0.09, 0.04, 0.0))[None].astype(np.float32)
    return ViewScene(
        folder=Path("known-box"), object_vertices=np.asarray(box.vertices), object_faces=np.asarray(box.faces),
        patch_vertices=pv, patch_faces=pf, patch_weight=pw, patch_source=ps,
        points=points.astype(np.float32), normals=normals.astype(np.float32),
        region_ids=np.flatnonzero(in_region), anchor=np.array([0.05, 0.0, 0.0]), region_normal=np.array([1.0, 0, 0]),
        hand_vertices=hand_vertices, hand_faces=np.asarray(hand.faces), grasps=[{"metrics": {"q": 1.0}}],
        doc={"mesh": {"units": "m"}}, object_closed=True,
    )


def _pixel(image: np.ndarray, cam: R.Camera, point) -> np.ndarray:
    xy, _ = cam.project(np.asarray(point, dtype=float)[None])
    x, y = xy[0]
    assert abs(x) < 0.9 and abs(y) < 0.9, f"{point} is out of the tile ({x:.2f}, {y:.2f})"
    col, row = int((x + 1) / 2 * TILE), int((1 - (y + 1) / 2) * TILE)
    return image[row, col, :3]


def test_known_scene_pixels(tmp_path):
    import matplotlib.image

    scene = _box_scene()
    out = R.render_scene(scene, tmp_path / "sheet.png", tile_px=TILE)
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (TILE, TILE)
    cam = R.region_camera(scene)
    region = _pixel(image, cam, (0.05, -0.01, -0.012))  # on the +x face, inside the region
    assert region[0] > region[1] + 0.25 and region[0] > region[2] + 0.3, region  # orange
    top = _pixel(image, cam, (0.02, -0.02, 0.05))  # the top face: object, not region
    assert np.ptp(top) < 0.06 and 0.25 < top.mean() < 0.85, top  # grey
    hand = _pixel(image, cam, (0.09, 0.04, 0.0))
    assert hand[0] > hand[1] > hand[2] and hand[0] > 0.5, hand  # skin
    corner = image[-3, 3, :3]
    np.testing.assert_allclose(corner, 1.0, atol=0.01)  # background


def test_region_camera_looks_at_the_region_from_above_its_normal():
    cam = R.region_camera(_box_scene())
    assert cam.back[0] > 0.5 and cam.back[2] > 0.7  # 55 degrees off +x, towards +z
    assert cam.up[2] > 0.5
    np.testing.assert_allclose(np.cross(cam.right, cam.up), cam.back, atol=1e-9)


def test_sheet_of_the_real_run_has_one_tile_per_grasp(run_scene, tmp_path):
    import matplotlib.image

    out = R.render_scene(run_scene, tmp_path / "sheet.png", cols=2, tile_px=120)
    image = matplotlib.image.imread(out)
    rows = (run_scene.num_grasps + 1) // 2
    assert image.shape[:2] == (rows * 120, 2 * 120)
    # Every tile holds some skin-coloured (hand) pixels.
    for g in range(run_scene.num_grasps):
        r, c = divmod(g, 2)
        tile = image[r * 120:(r + 1) * 120, c * 120:(c + 1) * 120, :3]
        skin = (tile[..., 0] > tile[..., 1] + 0.08) & (tile[..., 1] > tile[..., 2] + 0.05) & (tile[..., 0] > 0.5)
        assert skin.mean() > 0.02, f"tile {g} shows no hand"


def test_layout_and_bad_options(run_scene, tmp_path):
    assert R.sheet_layout(20, None) == (4, 5)
    assert R.sheet_layout(3, 8) == (1, 3)
    with pytest.raises(InputError, match="--cols"):
        R.render_scene(run_scene, tmp_path / "x.png", cols=0)
    assert not (tmp_path / "x.png").exists()


def test_a_point_cloud_run_draws_its_points(run_scene, tmp_path):
    import dataclasses

    import matplotlib.image

    cloud = dataclasses.replace(run_scene, object_vertices=None, object_faces=None,
                                patch_vertices=np.zeros((0, 3)), patch_faces=np.zeros((0, 3), np.int64),
                                patch_weight=np.zeros(0, np.float32), patch_source=np.zeros(0, bool))
    out = R.render_scene(cloud, tmp_path / "cloud.png", grasps=[0], tile_px=240)
    img = matplotlib.image.imread(out)[..., :3]
    orange = (img[..., 0] > 0.7) & (img[..., 1] < 0.5) & (img[..., 2] < 0.35)
    assert orange.sum() > 20
