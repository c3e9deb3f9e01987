"""`regiongrasp view`: write (or refresh) an output folder's viewer.html; open or serve it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json


@guarded
def view(
    outdir: Annotated[Path, typer.Argument(help="A `generate` output folder (with grasps.json).")],
    *,
    open_page: Annotated[bool, typer.Option("--open", help="Open the page in the system's web browser.")] = False,
    serve: Annotated[bool, typer.Option("--serve", help="Serve the folder on 127.0.0.1 until Ctrl-C.")] = False,
    port: Annotated[int, typer.Option("--port", help="Port for --serve, 0..65535 (0: any free port).")] = 0,
    serve_seconds: Annotated[Optional[float], typer.Option("--serve-seconds", help="Stop serving after this many seconds.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the page's path (and URL) as JSON on stdout.")] = False,
) -> None:
    """Write OUTDIR/viewer.html: one self-contained page (no network needed) with the object,
    the condition region, every grasp (one at a time or overlaid) and its metrics."""
    import sys
    import warnings

    from regiongrasp_cli.errors import RegionGraspWarning
    from regiongrasp_cli.view.html import write_viewer
    from regiongrasp_cli.view.serve import check_serve_options, serve_folder

    if serve:
        check_serve_options(port, serve_seconds)  # before the page is written
    page = write_viewer(outdir)
    if not serve:
        if json_out:
            print_json({"viewer": str(page)})
        else:
            typer.echo(str(page))
        if open_page:
            import webbrowser

            if not webbrowser.open(page.resolve().as_uri()):
                warnings.warn(f"no web browser found; open {page} yourself", RegionGraspWarning, stacklevel=1)
        return

    def ready(url: str) -> None:
        if json_out:
            print_json({"viewer": str(page), "url": url})
        else:
            typer.echo(url)
        sys.stdout.flush()
        print("serving on the loopback only; Ctrl-C to stop", file=sys.stderr)
        if open_page:
            import webbrowser

            if not webbrowser.open(url):
                warnings.warn(f"no web browser found; open {url} yourself", RegionGraspWarning, stacklevel=1)

    serve_folder(outdir, port=port, seconds=serve_seconds, on_ready=ready)
