"""--overwrite replaces a previous run folder only; the user's other folders are never deleted."""

import json
from pathlib import Path

import pytest

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import MAX_GRASPS, check_decoded, json_depth
from regiongrasp_cli.rundir.format import FORMAT
from regiongrasp_cli.rundir.write import check_output_dir, is_run_folder


def test_a_folder_of_the_users_is_refused_and_kept(tmp_path):
    mine = tmp_path / "mine"
    (mine / "sub").mkdir(parents=True)
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(InputError, match="is not a regiongrasp run folder"):
        check_output_dir(mine, overwrite=True)
    assert (mine / "notes.txt").read_text() == "keep me" and (mine / "sub").is_dir()


def test_a_previous_run_folder_may_be_replaced(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "grasps.json").write_text(json.dumps({"format": FORMAT, "grasps": []}, indent=1))
    assert is_run_folder(run)
    assert check_output_dir(run, overwrite=True) == run
    with pytest.raises(InputError, match="pass --overwrite"):
        check_output_dir(run, overwrite=False)


def test_a_run_folder_holding_a_file_of_the_users_is_refused_and_kept(tmp_path):
    run = tmp_path / "run"
    (run / "hands").mkdir(parents=True)
    (run / "grasps.json").write_text(json.dumps({"format": FORMAT, "grasps": []}, indent=1))
    (run / "hands" / "grasp_000.obj").write_text("v 0 0 0\n")
    for name in ("report.json", "viewer.html", "sheet.png"):
        (run / name).write_text("x")
    assert check_output_dir(run, overwrite=True) == run  # only what the tool writes
    (run / "input.obj").write_text("v 1 2 3\n")
    with pytest.raises(InputError, match="holds input.obj, which regiongrasp did not write"):
        check_output_dir(run, overwrite=True)
    (run / "input.obj").unlink()
    (run / "hands" / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="notes.txt, which regiongrasp did not write"):
        check_output_dir(run, overwrite=True)
    assert (run / "hands" / "notes.txt").read_text() == "mine"


def test_run_files_name_what_the_writers_write():
    from regiongrasp_cli.metrics.report import HISTOGRAMS
    from regiongrasp_cli.rundir.format import RUN_FILES
    from regiongrasp_cli.view.html import VIEWER_NAME
    from regiongrasp_cli.view.render import default_sheet

    assert {HISTOGRAMS, VIEWER_NAME, default_sheet(".").name} <= RUN_FILES


def test_a_fake_marker_elsewhere_in_the_file_does_not_count(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "grasps.json").write_text(json.dumps({"other": "x" * 400, "format": FORMAT}))
    assert not is_run_folder(run)


def test_sizes_are_bounded_with_the_limit_named():
    with pytest.raises(InputError, match=f"1..{MAX_GRASPS}"):
        check_decoded(MAX_GRASPS + 1, 1)
    with pytest.raises(InputError, match="the limit is 100000"):
        check_decoded(2, 1_000_000)
    deep = []
    for _ in range(100):
        deep = [deep]
    with pytest.raises(InputError, match="deeper than 64"):
        json_depth(deep)
    assert json_depth({"a": [1, {"b": 2}]}) == 3


def test_npz_arrays_are_bounded_before_they_inflate(tmp_path):
    """check_npz judges from the zip directory and the .npy headers, so a member past the
    limit is refused without inflating it; within the limits the file passes."""
    import numpy as np

    from regiongrasp_cli.limits import MAX_NPZ_ARRAY_BYTES, check_npz
    from tests.reliability.bad_inputs import npz_lying_header

    path = tmp_path / "a.npz"
    np.savez_compressed(path, big=np.zeros(2**19), small=np.zeros(10))  # 4 MiB of zeros, 8 KiB on disk
    check_npz(path)
    with pytest.raises(InputError, match=r"array 'big' would inflate to 4 MiB; the limit is 1 MiB"):
        check_npz(path, array_limit=2**20)
    with pytest.raises(InputError, match="would inflate to more than 3 MiB, the limit"):
        check_npz(path, total_limit=3 * 2**20)
    lying = npz_lying_header(tmp_path / "b.npz", {"small": np.zeros(3)}, "big", (2**40,))
    with pytest.raises(InputError, match=f"array 'big' would inflate to {2**42 // 2**20} MiB; "
                                         f"the limit is {MAX_NPZ_ARRAY_BYTES // 2**20} MiB"):
        check_npz(lying)
    (tmp_path / "c.npz").write_bytes(b"not a zip")
    check_npz(tmp_path / "c.npz")  # np.load reports what it is


def test_cli_overwrite_keeps_a_non_run_folder(tmp_path):
    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app

    mine = tmp_path / "out"
    mine.mkdir()
    (mine / "mesh.obj").write_text("v 0 0 0\n")
    mug = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
    result = CliRunner().invoke(app, ["generate", str(mug), "--center", "0,-0.04,0.045", "-n", "2",
                                      "-o", str(mine), "--overwrite", "--metrics", "none"])
    assert result.exit_code == 2 and "not a regiongrasp run folder" in result.stderr
    assert (mine / "mesh.obj").read_text() == "v 0 0 0\n"


def test_cli_overwrite_keeps_the_input_mesh_inside_a_run_folder(tmp_path):
    # the probe's case: the mesh and a notes file copied into a previous run folder, then
    # that folder overwritten: exit 0 and both gone; now refused and kept
    import shutil

    from typer.testing import CliRunner

    from regiongrasp_cli.cli import app

    mug = Path(__file__).resolve().parents[2] / "examples" / "mug.obj"
    run = tmp_path / "R"
    args = ["--center", "0,-0.04,0.045", "-n", "1", "--metrics", "none", "-o", str(run)]
    assert CliRunner().invoke(app, ["generate", str(mug), *args]).exit_code == 0
    shutil.copy(mug, run / "input.obj")
    result = CliRunner().invoke(app, ["generate", str(run / "input.obj"), *args, "--overwrite"])
    assert result.exit_code == 2 and "holds input.obj, which regiongrasp did not write" in result.stderr
    assert (run / "input.obj").read_bytes() == mug.read_bytes()
