"""Fuzzing the readers of generate output folders (metrics' `load_run`, the viewer's
`load_view_scene`): mangled grasps.npz bytes, mangled arrays and mangled grasps.json must give
an InputError (one line at the CLI) or a valid result, never another exception.

Crashers found are kept in `corpus/` as small JSON recipes (which array or key, mangled how)
and replayed on every run (`test_corpus_replays`)."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.rundir.read import load_run
from regiongrasp_cli.view.scene import load_view_scene
from tests.view.folder import make_output_folder

CORPUS = Path(__file__).parent / "corpus"
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
READERS = (load_run, load_view_scene)


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    folder = make_output_folder(tmp_path_factory.mktemp("fuzz") / "run", k=2)  # a real mug run
    for reader in READERS:  # the unmangled folder reads
        reader(folder)
    return folder


def _check_all_readers(folder: Path) -> None:
    for reader in READERS:
        try:
            reader(folder)
        except InputError as exc:
            assert "\n" not in str(exc).strip() and str(exc).strip(), repr(exc)


def _with(good_run: Path, tmp: Path, name: str, data: bytes) -> Path:
    folder = tmp / "case"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(good_run, folder)
    (folder / name).write_bytes(data)
    return folder


@FUZZ
@given(cut=st.integers(0, 4000), junk=st.binary(max_size=64), flip=st.integers(0, 4000))
def test_mangled_npz_bytes(good_run, tmp_path, cut, junk, flip):
    raw = bytearray((good_run / "grasps.npz").read_bytes())
    if flip < len(raw):
        raw[flip] ^= 0xFF
    _check_all_readers(_with(good_run, tmp_path, "grasps.npz", bytes(raw[:cut]) + junk))


ARRAY_KEYS = ("vertices", "faces", "sealed_faces", "object_points", "object_normals", "region_point_ids",
              "transl", "hand_pose", "vs_thumb_pulp")
ODD_VALUES = st.sampled_from([np.nan, np.inf, -np.inf, 1e30, -1, 0, 10**9])


def mutate_npz(good_run: Path, key: str, how: str, value: float) -> bytes:
    """grasps.npz of `good_run` with array `key` dropped / emptied / made a scalar / given one
    odd value / flattened / turned to strings."""
    with np.load(good_run / "grasps.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    a = arrays[key]
    if how == "drop":
        del arrays[key]
    elif how == "empty":
        arrays[key] = a[:0]
    elif how == "scalar":
        arrays[key] = np.asarray(value)
    elif how == "value":
        a = a.astype(np.float64).copy()
        a.flat[0] = value
        arrays[key] = a.astype(arrays[key].dtype) if np.isfinite(value) and arrays[key].dtype.kind == "i" else a
    elif how == "reshape":
        arrays[key] = a.reshape(-1)
    else:
        arrays[key] = a.astype(np.str_)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


@FUZZ
@given(key=st.sampled_from(ARRAY_KEYS), how=st.sampled_from(["drop", "empty", "scalar", "value", "reshape", "dtype"]),
       value=ODD_VALUES)
def test_mangled_npz_arrays(good_run, tmp_path, key, how, value):
    _check_all_readers(_with(good_run, tmp_path, "grasps.npz", mutate_npz(good_run, key, how, value)))


JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                           lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                           max_leaves=8)


def mutate_json(good_run: Path, path: list, value, cut: int) -> bytes:
    """grasps.json of `good_run` with the value at `path` replaced, truncated when cut % 3 == 0."""
    doc = json.loads((good_run / "grasps.json").read_text())
    node = doc
    for step in path[:-1]:
        if isinstance(node, dict) and step in node:
            node = node[step]
        elif isinstance(node, list) and node and step == 0:
            node = node[0]
        else:
            node = None
            break
    if isinstance(node, dict):
        node[path[-1]] = value
    text = json.dumps(doc, allow_nan=True)
    if cut < len(text) and cut % 3 == 0:
        text = text[:cut]
    return text.encode()


@FUZZ
@given(path=st.lists(st.sampled_from(["grasps", "region", "mesh", "units", 0, "metrics", "center_point_id"]),
                     min_size=1, max_size=3), value=JSON_VALUES, cut=st.integers(0, 2000))
def test_mangled_grasps_json(good_run, tmp_path, path, value, cut):
    _check_all_readers(_with(good_run, tmp_path, "grasps.json", mutate_json(good_run, path, value, cut)))


@pytest.mark.parametrize("case", sorted(CORPUS.glob("*.json")), ids=lambda p: p.stem)
def test_corpus_replays(good_run, tmp_path, case):
    """Each corpus file is a recipe: {"file": "grasps.npz", "key", "how", "value"} or
    {"file": "grasps.json", "path", "value"} (a crasher the fuzzer once found)."""
    r = json.loads(case.read_text())
    if r["file"] == "grasps.npz":
        data = mutate_npz(good_run, r["key"], r["how"], float(r.get("value", 0)))
    else:
        data = mutate_json(good_run, r["path"], r.get("value"), 1)
    _check_all_readers(_with(good_run, tmp_path, r["file"], data))
