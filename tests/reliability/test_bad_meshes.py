"""Bad mesh files and bad region choices (`generate`, `region`): one `error:` line, a
non-zero exit, no traceback, nothing new on disk (tests/reliability/bad_inputs.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from tests.reliability.bad_inputs import OK, as_bytes, box, cases, gen, ids, mesh_bytes, region, run_case

pytestmark = pytest.mark.filterwarnings("ignore")
MODULE = __name__.rpartition(".")[2]


def corrupt(suffix: str) -> bytes:
    """Plausible first bytes of the format followed by junk."""
    good = as_bytes(mesh_bytes(suffix))
    rng = np.random.default_rng(0)
    return good[:16] + rng.integers(0, 256, 400, dtype=np.uint8).tobytes()


def truncated(suffix: str) -> bytes:
    good = as_bytes(mesh_bytes(suffix))
    return good[: int(len(good) * 0.6)]


def _corrupt(cmd, suffix):
    def setup(env):
        path = env.file(f"bad{suffix}", corrupt(suffix))
        return gen(env, path) if cmd == "generate" else region(env, path)
    return setup


def _truncated(cmd, suffix):
    def setup(env):
        path = env.file(f"cut{suffix}", truncated(suffix))
        return gen(env, path) if cmd == "generate" else region(env, path)
    return setup


def zero_area(env):
    v = np.array([[0, 0, 0], [0.05, 0, 0], [0.1, 0, 0], [0.02, 0, 0]], float)
    mesh = trimesh.Trimesh(v, [[0, 1, 2], [1, 2, 3], [0, 2, 3]], process=False)
    return region(env, env.file("flat.obj", mesh.export(file_type="obj")))


def non_manifold(env):
    """Two boxes sharing one edge, plus a fin: edges with 3+ faces. Not closed either:
    metrics need a solid, so generate with metrics must refuse it (or repair it)."""
    a = box()
    b = box()
    b.apply_translation((0.06, 0.05, 0))
    fin = trimesh.Trimesh([[0, 0, 0.02], [0.03, 0, 0.05], [0, 0.025, 0.02]], [[0, 1, 2]])
    mesh = trimesh.util.concatenate([a, b, fin])
    return [a for a in gen(env, env.file("nonmanifold.obj", mesh.export(file_type="obj"))) if a != "--no-metrics"] + ["--metrics", "full", "--no-simulate"]


def far_center(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    args = gen(env, path)
    args[args.index("--center") + 1] = "5,5,5"
    return args


def point_index_out_of_range(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    args = gen(env, path)
    i = args.index("--center")
    args[i:i + 2] = ["--point-index", "999999"]
    return args


def bad_center_text(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    args = region(env, path)
    args[args.index("--center") + 1] = "1,nan,2"
    return args


def bad_centers_csv(env):
    path = env.file("box.obj", mesh_bytes(".obj"))
    csv = env.file("centres.csv", "x,y,z\n0.01,0.02\nfoo,bar,baz\n")
    args = gen(env, path)
    i = args.index("--center")
    args[i:i + 2] = ["--centers-csv", str(csv)]
    return args


def missing_mesh_in_list(env):
    lst = env.file("meshes.txt", "nothere.obj\n")
    args = gen(env, Path("x"))
    args.remove("x")
    return args + ["--mesh-list", str(lst)]


def unsupported_format(env):
    return region(env, env.file("box.3ds", b"\x4d\x4d\x00\x00"))


def nan_vertices_mesh(env):
    return region(env, env.file("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"))


def empty_mesh(env):
    return region(env, env.file("empty.obj", b""))


def face_index_out_of_range(env):
    return region(env, env.file("faces.off", "OFF\n3 1 0\n0 0 0\n0.05 0 0\n0 0.05 0\n3 0 1 7\n"))


def repeated_point_cloud(env):
    """A million-line cloud of one point: it hung the normal estimate for minutes."""
    return region(env, env.file("same.obj", "v 0.1 0.2 0.3\n" * 200_000))


def _with_report(args: list[str]) -> list[str]:
    """generate with its default (quick) report, which a complete folder holds."""
    return [a for a in args if a != "--no-metrics"]


def _relative(text: str) -> str:
    """The OBJ with each face's indices written relative to the vertices before it (-1 = last)."""
    out, count = [], 0
    for line in text.splitlines():
        if line.startswith("v "):
            count += 1
        if line.startswith("f "):
            line = "f " + " ".join(str(int(x.split("/")[0]) - count - 1) for x in line.split()[1:])
        out.append(line)
    return "\n".join(out) + "\n"


def _encoded(name, encode):
    """The box OBJ re-encoded (`encode(text) -> bytes`): still a valid mesh file."""
    def setup(env):
        text = as_bytes(mesh_bytes(".obj")).decode("utf-8")
        return _with_report(gen(env, env.file(name, encode(text))))
    return setup


def stl_wrong_count(env):
    """A binary STL whose header counts one triangle too many: read by its length."""
    good = bytearray(box().export(file_type="stl"))
    good[80:84] = (int.from_bytes(good[80:84], "little") + 1).to_bytes(4, "little")
    return _with_report(gen(env, env.file("count.stl", bytes(good))))


def _special_path(kind):
    def setup(env):
        import os

        path = env.inputs / "special.obj"
        if kind == "fifo":
            os.mkfifo(path)
        elif kind == "directory":
            path.mkdir()
        else:
            os.symlink(path, path)  # a link to itself: a loop
        return region(env, path)
    return setup


def far_from_origin(env):
    """A box 1,000 km from its origin (float32 would collapse it): a complete run."""
    mesh = box()
    mesh.apply_translation((1e6, -1e6, 1e6))
    args = gen(env, env.file("far.obj", mesh.export(file_type="obj")))
    args[args.index("--center") + 1] = "1000000.03,-1000000,1000000"
    return [a for a in args if a != "--no-metrics"] + ["--metrics", "full", "--no-simulate"]


CASES = cases(MODULE, [
    *[(f"corrupt {s[1:].upper()}", "generate" if i % 2 else "region", _corrupt("generate" if i % 2 else "region", s))
      for i, s in enumerate((".obj", ".ply", ".stl", ".off", ".glb"))],
    *[(f"truncated {s[1:].upper()}", "region" if i % 2 else "generate", _truncated("region" if i % 2 else "generate", s))
      for i, s in enumerate((".obj", ".ply", ".stl", ".off", ".glb"))],
    ("empty mesh file", "region", empty_mesh),
    ("unsupported format (.3ds)", "region", unsupported_format),
    ("NaN vertex in mesh", "region", nan_vertices_mesh),
    ("face indexes a missing vertex", "region", face_index_out_of_range),
    ("zero-area mesh", "region", zero_area),
    ("point cloud of one point repeated", "region", repeated_point_cloud),
    ("OBJ in UTF-16 with a BOM", "generate", _encoded("u16.obj", lambda t: t.encode("utf-16")), OK),
    ("OBJ with a latin-1 comment", "generate", _encoded("latin1.obj", lambda t: ("# caf\xe9\n" + t).encode("latin-1")), OK),
    ("OBJ with a UTF-8 BOM", "generate", _encoded("bom.obj", lambda t: t.encode("utf-8-sig")), OK),
    ("OBJ with relative (negative) face indices", "generate", _encoded("rel.obj", lambda t: _relative(t).encode()), OK),
    ("binary STL with a wrong triangle count", "generate", stl_wrong_count, OK),
    ("mesh path is a FIFO", "region", _special_path("fifo"), r"mesh path is a FIFO, not a regular file"),
    ("mesh path is a directory", "region", _special_path("directory"), r"mesh path is a directory"),
    ("mesh path is a symlink loop", "region", _special_path("loop"), r"mesh path is a symlink loop"),
    ("non-manifold open mesh, with metrics", "generate", non_manifold, OK),
    ("mesh 1,000 km from its origin, with metrics", "generate", far_from_origin, OK),
    ("--center 5 m off the surface", "generate", far_center),
    ("--point-index out of range", "generate", point_index_out_of_range),
    ("--center with NaN", "region", bad_center_text),
    ("malformed --centers-csv", "generate", bad_centers_csv),
    ("--mesh-list names a missing file", "generate", missing_mesh_in_list),
])


@pytest.mark.parametrize("kind,command,setup,expect", CASES, ids=ids(CASES))
def test_bad_input_gives_one_line(kind, command, setup, expect, env, capsys):
    run_case(MODULE, kind, command, setup, expect, env, capsys)
