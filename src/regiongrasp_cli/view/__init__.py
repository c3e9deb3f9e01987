"""Seeing a generate output folder: a self-contained HTML viewer and PNG contact sheets.

    from regiongrasp_cli.view import load_view_scene, write_viewer, render_sheet
    scene = load_view_scene("run/")      # the folder's meshes, region and metrics
    write_viewer("run/")                 # run/viewer.html, no network needed to open it
    render_sheet("run/", "run/sheet.png")  # one tile per grasp, offscreen (matplotlib)
"""

from regiongrasp_cli.view.html import write_viewer
from regiongrasp_cli.view.render import render_sheet
from regiongrasp_cli.view.scene import ViewScene, load_view_scene

__all__ = ["ViewScene", "load_view_scene", "render_sheet", "write_viewer"]
