"""The colours every view of a result shares (RGB in [0, 1]), matching scene.glb and region.ply."""

OBJECT_RGB = (0.70, 0.70, 0.72)
REGION_RGB = (0.90, 0.31, 0.12)
ANCHOR_RGB = (0.08, 0.35, 0.90)
HAND_RGB = (0.88, 0.67, 0.55)
BACKGROUND_RGB = (1.0, 1.0, 1.0)


def css(rgb: tuple[float, float, float]) -> str:
    """'#rrggbb' of an RGB triple in [0, 1]."""
    return "#" + "".join(f"{round(255 * max(0.0, min(1.0, c))):02x}" for c in rgb)
