"""The colours of every output, in one table: result files, views, report charts.

It sits at the package's top level, beside outputs.py, because both the run folder's writer
(rundir) and the views (view, which read run folders) use it.

Each colour of a result has two encodings, each exactly as the examples' outputs have it:
- `*_RGB8`: 8-bit RGB written into files: region.ply's point colours (`regiongrasp region`
  and `generate`) and scene.glb's vertex colours;
- `*_RGB`: RGB in [0, 1], what the views draw: the contact sheet (`regiongrasp render`) and
  viewer.html's materials and legend (`css`).
They were written apart and have drifted: object grey 170 in the files against 0.70, 0.70,
0.72 (178.5, 178.5, 183.6) in the views; region 230, 80, 30 against 0.90, 0.31, 0.12;
anchor 20, 90, 230 against 0.08, 0.35, 0.90; hand 224, 172, 140 against 0.88, 0.67, 0.55.
Making each one value would change the examples' region.ply and scene.glb, or their
contact sheet and viewer.html; until that is decided, both are kept here, side by side.
"""

OBJECT_RGB = (0.70, 0.70, 0.72)
OBJECT_RGB8 = (170, 170, 170)
REGION_RGB = (0.90, 0.31, 0.12)
REGION_RGB8 = (230, 80, 30)
ANCHOR_RGB = (0.08, 0.35, 0.90)
ANCHOR_RGB8 = (20, 90, 230)
HAND_RGB = (0.88, 0.67, 0.55)
HAND_RGB8 = (224, 172, 140)
BACKGROUND_RGB = (1.0, 1.0, 1.0)

# the report's histograms (metrics.report): bars, the mean marker, the legend's frame
HISTOGRAM_BAR_CSS = "#4c72b0"
HISTOGRAM_MEAN_CSS = "#dd8452"
LEGEND_EDGE_CSS = "#bbbbbb"


def css(rgb: tuple[float, float, float]) -> str:
    """'#rrggbb' of an RGB triple in [0, 1]."""
    return "#" + "".join(f"{round(255 * max(0.0, min(1.0, c))):02x}" for c in rgb)
