"""`regiongrasp view` and `regiongrasp render` through CliRunner, and once through main()."""

import json
import threading
import urllib.error
import urllib.request

import pytest
from typer.testing import CliRunner

from regiongrasp_cli.cli import app, main
from regiongrasp_cli.view.serve import make_server, serve_folder

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_view_writes_the_page_and_prints_its_path(run_copy):
    result = invoke("view", run_copy, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == {"viewer": str(run_copy / "viewer.html")}
    assert (run_copy / "viewer.html").stat().st_size > 10_000


def test_view_open_uses_the_system_browser(run_copy, monkeypatch):
    opened = []
    monkeypatch.setattr("webbrowser.open", lambda url: opened.append(url) or True)
    result = invoke("view", run_copy, "--open")
    assert result.exit_code == 0, result.output
    assert opened == [(run_copy / "viewer.html").resolve().as_uri()]


def test_view_open_without_a_browser_warns(run_copy, monkeypatch):
    monkeypatch.setattr("webbrowser.open", lambda url: False)
    result = invoke("view", run_copy, "--open")
    assert result.exit_code == 0
    assert "no web browser found" in result.stderr


@pytest.mark.parametrize("make_bad", ["missing", "empty", "file"])
def test_bad_folders_are_one_line_and_exit_2(tmp_path, make_bad):
    target = tmp_path / "x"
    if make_bad == "empty":
        target.mkdir()
    elif make_bad == "file":
        target.write_text("hi")
    for command in ("view", "render"):
        result = invoke(command, target)
        assert result.exit_code == 2, result.output
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in result.output
    assert not (tmp_path / "x" / "viewer.html").exists()


def test_serve_answers_on_the_loopback_then_stops(run_copy):
    (run_copy / "viewer.html").write_text("<html>hello</html>")
    urls = []
    got = {}

    def fetch(url):
        urls.append(url)
        with urllib.request.urlopen(url, timeout=10) as reply:
            got["status"], got["body"] = reply.status, reply.read()
        try:  # a path outside the folder is not served
            urllib.request.urlopen(url.replace("viewer.html", "../../etc/passwd"), timeout=10)
            got["escape"] = "served"
        except urllib.error.HTTPError as exc:
            got["escape"] = exc.code

    serve_folder(run_copy, seconds=1.0, on_ready=lambda url: threading.Thread(target=fetch, args=(url,)).start())
    assert urls[0].startswith("http://127.0.0.1:")
    assert got["status"] == 200 and got["body"] == b"<html>hello</html>"
    assert got["escape"] == 404


def test_serve_command_prints_the_url(run_copy):
    result = invoke("view", run_copy, "--serve", "--serve-seconds", "0.3")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip().startswith("http://127.0.0.1:") and result.stdout.strip().endswith("/viewer.html")
    assert "Ctrl-C" in result.stderr


def test_a_busy_port_is_an_input_error(run_copy):
    server = make_server(run_copy)
    try:
        port = server.server_address[1]
        result = invoke("view", run_copy, "--serve", "--port", port, "--serve-seconds", "0.2")
        assert result.exit_code == 2 and "cannot serve on 127.0.0.1" in result.stderr
    finally:
        server.server_close()


def test_render_writes_a_png(run_copy, tmp_path):
    out = tmp_path / "sheet.png"
    result = invoke("render", run_copy, "--out", out, "--cols", "5", "--tile-px", "64", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == {"sheet": str(out)}
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = invoke("render", run_copy, "--out", out)
    assert again.exit_code == 2 and "--overwrite" in again.stderr
    assert invoke("render", run_copy, "--cols", "0").exit_code == 2


def test_render_default_goes_into_the_folder_through_main(run_copy, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["render", str(run_copy), "--tile-px", "48"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == str(run_copy / "sheet.png")
    assert (run_copy / "sheet.png").is_file()


def test_render_out_naming_the_default_sheet_refreshes_it(run_copy):
    sheet = run_copy / "sheet.png"
    sheet.write_bytes(b"old")
    for out in (sheet, run_copy / "." / "sheet.png"):  # the folder's own sheet, however it is spelled
        result = invoke("render", run_copy, "--out", out, "--tile-px", "48")
        assert result.exit_code == 0, result.output
        assert sheet.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        sheet.write_bytes(b"old")
    other = run_copy / "other.png"
    other.write_bytes(b"old")
    assert invoke("render", run_copy, "--out", other).exit_code == 2  # any other file still needs --overwrite
    assert other.read_bytes() == b"old"


def _get(port, path, host=None):
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}")
    if host is not None:
        request.add_unredirected_header("Host", host)
    try:
        with urllib.request.urlopen(request, timeout=10) as reply:
            return reply.status, reply.read()
    except urllib.error.HTTPError as exc:
        return exc.code, b""


def test_serve_gives_only_regular_files_inside_the_folder(run_copy, tmp_path):
    (run_copy / "viewer.html").write_text("<html>hello</html>")
    secret = tmp_path / "secret.txt"
    secret.write_text("not yours")
    (run_copy / "hands" / "link.obj").symlink_to(secret)
    (run_copy / "inside.html").symlink_to(run_copy / "viewer.html")
    server = make_server(run_copy)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        port = server.server_address[1]
        assert _get(port, "/") == (200, b"<html>hello</html>")
        assert _get(port, "/inside.html")[0] == 200  # a link that stays inside is a file inside
        assert _get(port, "/hands/link.obj")[0] == 404
        assert _get(port, "/hands/")[0] == 404  # no listings
        assert _get(port, "/%2e%2e/secret.txt")[0] == 404
        assert _get(port, "/viewer.html", host=f"localhost:{port}")[0] == 200
        assert _get(port, "/viewer.html", host="evil.example:80")[0] == 403
    finally:
        server.shutdown()
        server.server_close()


@pytest.mark.parametrize("seconds", ["nan", "inf", "-1"])
def test_serve_seconds_must_be_a_positive_number(run_copy, seconds):
    result = invoke("view", run_copy, "--serve", "--serve-seconds", seconds)
    assert result.exit_code == 2 and "--serve-seconds must be a positive number" in result.stderr
