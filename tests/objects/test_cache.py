import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from regiongrasp_cli.objects import cache
from regiongrasp_cli.objects.families import make_object
from regiongrasp_cli.objects.sdf import query_sdf

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _digest(folder: Path) -> dict[str, str]:
    return {f: hashlib.sha256((folder / f).read_bytes()).hexdigest() for f in cache.FILES}


@pytest.fixture
def box():
    return make_object("box", 5)


def test_cache_holds_mesh_sample_sdf_and_parts(tmp_path, monkeypatch, box):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    geo = cache.geometry(box, "box-0005")
    assert geo.folder.parent == tmp_path / "objects" and geo.key == cache.mesh_key(box)
    assert geo.mesh.is_watertight and len(geo.mesh.faces) == len(box.faces)
    assert geo.points.shape == (cache.NUM_POINTS, 3) and geo.normals.shape == (cache.NUM_POINTS, 3)
    assert geo.points.dtype == np.float32
    # sample on the surface: the cached SDF is ~0 there and points outward along the normals
    p = torch.as_tensor(geo.points, dtype=torch.float64)
    assert query_sdf(geo.sdf, p).abs().max() < 1e-3
    assert (query_sdf(geo.sdf, p + 0.003 * torch.as_tensor(geo.normals, dtype=torch.float64)) > 0.002).all()
    assert all(len(part.vertices) <= cache.MAX_HULL_VERTICES for part in geo.convex)
    assert not list((tmp_path / "objects").glob(".build-*"))
    # the convex OBJ loads as one part per `o` group
    scene = trimesh.load(geo.folder / "convex.obj", force="scene", split_object=True, group_material=False)
    assert len(scene.geometry) == len(geo.convex)


def test_parts_alone_are_the_parts_a_build_stores(tmp_path, monkeypatch):
    # metrics needs only the convex parts: made without a build they must be the cache's own,
    # so a run scored before and after `generate` built the cache simulates the same shape
    mesh = make_object("mug", 3)
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    alone = cache.convex_parts_of(mesh)
    assert not (tmp_path / "objects").exists() or not any((tmp_path / "objects").iterdir())
    cache.ensure_geometry(mesh)
    built = cache.convex_parts_of(mesh)
    assert alone and len(alone) == len(built)
    for (va, fa), (vb, fb) in zip(alone, built):
        assert np.array_equal(va, vb) and np.array_equal(fa, fb)


def test_rebuild_gives_identical_files(tmp_path, monkeypatch, box):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "a"))
    first = _digest(cache.ensure_geometry(box))
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "b"))
    assert _digest(cache.ensure_geometry(box)) == first
    # a second call finds it and does not rebuild
    folder = cache.ensure_geometry(box)
    mtime = (folder / "geometry.safetensors").stat().st_mtime_ns
    cache.ensure_geometry(box)
    assert (folder / "geometry.safetensors").stat().st_mtime_ns == mtime


def test_a_broken_leftover_folder_is_replaced(tmp_path, monkeypatch, box):
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    broken = tmp_path / "objects" / cache.mesh_key(box)
    broken.mkdir(parents=True)
    (broken / "info.json").write_text("{")
    folder = cache.ensure_geometry(box)
    assert all((folder / f).is_file() for f in cache.FILES)


def test_two_processes_building_at_once(tmp_path, monkeypatch):
    # each process signals it is ready and waits for the other, so both build at the same time
    code = (
        "import os, sys, time; from pathlib import Path;"
        "from regiongrasp_cli.objects.library import load_mesh;"
        "from regiongrasp_cli.objects.cache import ensure_geometry;"
        "mesh = load_mesh('cup-0003'); sync = Path(sys.argv[1]);"
        "(sync / str(os.getpid())).touch();"
        "t = time.time()\n"
        "while len(list(sync.iterdir())) < 2 and time.time() - t < 60: time.sleep(0.01)\n"
        "print(ensure_geometry(mesh, 'cup-0003'))"
    )
    sync = tmp_path / "sync"
    sync.mkdir()
    env = {**os.environ, "REGIONGRASP_CACHE": str(tmp_path / "shared"), "PYTHONPATH": SRC}
    procs = [subprocess.Popen([sys.executable, "-c", code, str(sync)], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-500:] for o in outs]
    folders = {o[0].strip() for o in outs}
    assert len(folders) == 1
    root = tmp_path / "shared" / "objects"
    assert [p.name for p in root.iterdir()] == [Path(folders.pop()).name]  # no temp folders left
    # and the result is what one builder alone makes
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path / "serial"))
    alone = cache.ensure_geometry(make_object("cup", 3))
    assert _digest(alone) == _digest(next(root.iterdir()))


def test_pybullet_loads_the_convex_obj_as_one_shape_per_part(tmp_path, monkeypatch):
    pybullet = pytest.importorskip("pybullet")
    monkeypatch.setenv("REGIONGRASP_CACHE", str(tmp_path))
    geo = cache.object_geometry("mug-0001")
    client = pybullet.connect(pybullet.DIRECT)
    try:
        shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=str(geo.folder / "convex.obj"), physicsClientId=client)
        body = pybullet.createMultiBody(baseMass=0.2, baseCollisionShapeIndex=shape, physicsClientId=client)
        assert len(pybullet.getCollisionShapeData(body, -1, physicsClientId=client)) == len(geo.convex) > 1
    finally:
        pybullet.disconnect(client)
