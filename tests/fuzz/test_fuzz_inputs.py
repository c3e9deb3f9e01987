"""Property-based fuzzing of the input parsers: any input gives a result or an InputError,
never another exception (which the CLI would report as an internal error)."""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from regiongrasp_cli.cli._common import parse_vector
from regiongrasp_cli.errors import InputError
from regiongrasp_cli.mesh.load import load_mesh

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@FUZZ
@given(st.text(max_size=60))
def test_centre_parser_accepts_three_finite_numbers_or_says_why(text):
    try:
        values = parse_vector(text, "--center")
    except InputError as exc:
        assert "--center" in str(exc) and "\n" not in str(exc)
    else:
        assert len(values) == 3 and all(math.isfinite(v) for v in values)


# Seeds that look like each format, so the fuzzer gets past the first bytes of the parsers.
HEADS = {
    ".obj": b"v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n",
    ".ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
    ".stl": b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n",
    ".off": b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    ".glb": b"glTF\x02\x00\x00\x00",
    ".gltf": b'{"asset": {"version": "2.0"}, "meshes": [',
}


@pytest.mark.filterwarnings("ignore::regiongrasp_cli.errors.RegionGraspWarning")
@pytest.mark.parametrize("suffix", sorted(HEADS))
def test_mesh_loader_never_crashes_on_mangled_files(tmp_path, suffix):
    @FUZZ
    @given(cut=st.integers(0, len(HEADS[suffix])), junk=st.binary(max_size=80))
    def check(cut, junk):
        path = tmp_path / f"fuzz{suffix}"
        path.write_bytes(HEADS[suffix][:cut] + junk)
        try:
            load_mesh(path)
        except InputError as exc:
            assert "\n" not in str(exc)

    check()
