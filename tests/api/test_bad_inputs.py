"""Bad input to the Python API: one InputError with a one-line message, before any work."""

from pathlib import Path

import numpy as np
import pytest

import regiongrasp_cli as rg
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import MAX_DECODED, MAX_GRASPS
from regiongrasp_cli.mesh import load_mesh

MUG = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
CENTRE = (0.0, -0.04, 0.045)


def _mug():
    loaded = load_mesh(MUG)
    return loaded.vertices.copy(), loaded.faces.copy()


def _nan_vertices():
    v, f = _mug()
    v[7, 1] = np.nan
    return v, f


CASES = {
    "missing file": (dict(mesh="no/such/mug.obj", center=CENTRE), "not found"),
    "a folder": (dict(mesh=MUG.parent, center=CENTRE), "directory"),
    "not a mesh": (dict(mesh=42, center=CENTRE), "mesh must be"),
    "2-D vertices": (dict(mesh=(np.zeros((10, 2)), None), center=CENTRE), r"\(V, 3\)"),
    "text vertices": (dict(mesh=([["a", "b", "c"]], None), center=CENTRE), "numbers"),
    "NaN vertices": (dict(mesh=_nan_vertices(), center=CENTRE), "NaN"),
    "faces not triangles": (dict(mesh=(_mug()[0], _mug()[1][:, :2]), center=CENTRE), r"\(F, 3\)"),
    "float faces": (dict(mesh=(_mug()[0], _mug()[1].astype(float)), center=CENTRE), "integer"),
    "faces out of range": (dict(mesh=(_mug()[0], _mug()[1] + 10_000), center=CENTRE), "missing vertices"),
    "no region": (dict(mesh=MUG), "exactly one of"),
    "two regions": (dict(mesh=MUG, center=CENTRE, vertex=0), "exactly one of"),
    "centre NaN": (dict(mesh=MUG, center=(0.0, np.nan, 0.0)), "finite"),
    "centre infinite": (dict(mesh=MUG, center=(0.0, np.inf, 0.0)), "finite"),
    "centre of 2": (dict(mesh=MUG, center=(0.0, 0.1)), "3 numbers"),
    "centre text": (dict(mesh=MUG, center="0,0,0"), "3 numbers"),
    "centre far away": (dict(mesh=MUG, center=(1.0, 1.0, 1.0)), "from the surface"),
    "vertex out of range": (dict(mesh=MUG, vertex=10**6), "out of range"),
    "negative vertex": (dict(mesh=MUG, vertex=-1), "out of range"),
    "vertex not an int": (dict(mesh=MUG, vertex=1.5), "integer"),
    "n zero": (dict(mesh=MUG, center=CENTRE, n=0), f"1..{MAX_GRASPS}"),
    "n too many": (dict(mesh=MUG, center=CENTRE, n=MAX_GRASPS + 1), f"1..{MAX_GRASPS}"),
    "n x oversample": (dict(mesh=MUG, center=CENTRE, n=MAX_GRASPS, oversample=20), str(MAX_DECODED)),
    "seed negative": (dict(mesh=MUG, center=CENTRE, seed=-1), "--seed"),
    "top_k over n": (dict(mesh=MUG, center=CENTRE, n=2, top_k=3), "--top-k"),
    "metrics tier": (dict(mesh=MUG, center=CENTRE, metrics="most"), "quick, full or none"),
    "units": (dict(mesh=MUG, center=CENTRE, units="inch"), "--units"),
    "region size": (dict(mesh=MUG, center=CENTRE, region_size=500), "larger than"),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_input_is_one_input_error(case, model):
    kwargs, message = CASES[case]
    with pytest.raises(InputError, match=message) as info:
        model.generate(**kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kwargs, message", [
    (dict(weights="no/such.safetensors"), "not found"),
    (dict(hand="left"), "--hand"),
    (dict(device="tpu"), "--device"),
    (dict(threads=0), "--threads"),
])
def test_bad_load_model_arguments(kwargs, message):
    with pytest.raises(InputError, match=message):
        rg.load_model(**kwargs)
