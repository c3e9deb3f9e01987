"""The cheaper paths of the default `generate` metrics give the values of the plain ones:
one signed-distance query for many grasps, the simulator's object shape read back from the
user cache, OBJ files read by numpy, whole runs evaluated as one task, the Pillow histograms."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from regiongrasp_cli.metrics import evaluate as run_mod
from regiongrasp_cli.metrics import shapes as shapes_mod
from regiongrasp_cli.geometry.distance import signed_distance
from regiongrasp_cli.metrics.geometry import ObjectGeometry
from regiongrasp_cli.metrics.grasp import object_signed_distances
from regiongrasp_cli.metrics.report import histogram_png
from regiongrasp_cli.metrics.evaluate import evaluate_runs
from regiongrasp_cli.metrics.options import MetricsOptions
from regiongrasp_cli.physics import get_simulator
from regiongrasp_cli.physics.simulate import ObjectShape
from regiongrasp_cli.rundir.read import load_run, read_object_mesh
from tests.metrics.shapes import box, clamp_hand, write_run


@pytest.fixture
def run_dir(tmp_path):
    held, faces, sets = clamp_hand(0.001)
    away, _, _ = clamp_hand(0.001, shift=(0.0, 0.0, 0.5))
    sunk, _, _ = clamp_hand(0.004)
    tilted = held + np.array([0.002, -0.001, 0.003])
    return write_run(tmp_path / "run", np.stack([held, away, sunk, tilted, held]), faces, sets)


def test_batched_signed_distances_equal_grasp_by_grasp(run_dir):
    run = load_run(run_dir)
    geom = ObjectGeometry.build(run.object_vertices, run.object_faces, run.points, run.region_point_ids)
    batched = object_signed_distances(run.vertices, geom)
    assert batched.shape == run.vertices.shape[:2]
    for i, v in enumerate(run.vertices):
        assert np.array_equal(batched[i], signed_distance(v, geom.vertices, geom.faces, geom.sign))


def test_plain_obj_read_equals_trimesh(run_dir):
    import trimesh

    v, f = read_object_mesh(run_dir / "object.obj")
    mesh = trimesh.load(run_dir / "object.obj", file_type="obj", force="mesh", process=False)
    assert np.array_equal(v, np.asarray(mesh.vertices, dtype=np.float64))
    assert np.array_equal(f, np.asarray(mesh.faces))


def test_object_shape_round_trip_simulates_the_same():
    parts = [box((0.04, 0.04, 0.04)), box((0.02, 0.02, 0.02), (0.03, 0.0, 0.0))]
    shape = ObjectShape.from_parts(parts)
    again = ObjectShape.from_arrays(shape.to_arrays())
    assert np.array_equal(again.com, shape.com)
    assert all(np.array_equal(a, c) and np.array_equal(b, d) for (a, b), (c, d) in zip(shape.hulls, again.hulls))
    hand = box((0.01, 0.08, 0.08), (0.021, 0.0, 0.0))
    sim = get_simulator()
    from_parts = sim.displacement(hand.vertices, hand.faces, "fast-paths-parts", parts)
    from_shape = sim.displacement(hand.vertices, hand.faces, "fast-paths-shape", again)
    assert from_parts.displacement_cm == from_shape.displacement_cm


def _rows(folder, progress=None):
    rows = evaluate_runs([load_run(folder)], MetricsOptions(), progress=progress)
    return [{k: v for k, v in r.items() if k != "timings"} for r in rows]


def test_one_task_per_run_and_cached_shape_give_the_chunked_rows(run_dir, monkeypatch):
    monkeypatch.setattr(run_mod, "_RUNS", {})
    monkeypatch.setattr(shapes_mod, "_PARTS", {})
    chunked = _rows(run_dir, progress=lambda n: None)  # chunk by chunk; builds the shape cache
    cache = shapes_mod.shape_cache_file(load_run(run_dir), False)
    assert cache.is_file()
    monkeypatch.setattr(run_mod, "_RUNS", {})
    monkeypatch.setattr(shapes_mod, "_PARTS", {})
    monkeypatch.setitem(sys.modules, "trimesh", None)  # the cached path must not need it
    whole = _rows(run_dir)
    assert whole == chunked
    assert [r["index"] for r in whole] == list(range(5))


def test_damaged_shape_cache_is_rebuilt(run_dir, monkeypatch):
    run = load_run(run_dir)
    cache = shapes_mod.shape_cache_file(run, False)
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_bytes(b"not an npz")
    monkeypatch.setattr(shapes_mod, "_PARTS", {})
    shape = shapes_mod.convex_parts(run, False)
    assert isinstance(shape, ObjectShape) and len(shape.hulls) >= 1
    with np.load(cache, allow_pickle=False) as z:
        assert np.array_equal(z["com"], shape.com)


def test_histograms_are_a_png_of_the_panels(run_dir):
    from PIL import Image
    import io

    rows = evaluate_runs([load_run(run_dir)], MetricsOptions(simulate=False))
    png = histogram_png(rows)
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert image.shape == (585, 990, 3)
    bar = np.all(image == (0x4C, 0x72, 0xB0), axis=-1)
    assert bar.sum() > 500  # bars drawn
    json.dumps(rows)  # rows stay plain JSON values


def test_quick_tier_rows_are_the_full_rows_for_what_they_hold(run_dir):
    """The quick tier asks libigl about the thumb pulp alone; region contact (in contact and
    not, here) and every other value it holds are the full set's, the rest None."""
    from regiongrasp_cli.metrics.options import LEFT_OUT, tier_options

    run = load_run(run_dir)
    quick = evaluate_runs([run], tier_options("quick"))
    full = evaluate_runs([run], tier_options("full", simulate=False))
    left_out = {k for keys in LEFT_OUT.values() for k in keys}
    assert [r["region_contact"] for r in full] == [True, False, True, True, True]
    for q, f in zip(quick, full):
        assert all(q[k] is None for k in left_out if k in q)
        assert {k: v for k, v in q.items() if k not in left_out | {"timings"}} == \
            {k: v for k, v in f.items() if k not in left_out | {"timings"}}

