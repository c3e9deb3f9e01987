"""The distance tolerances that several parts of the package must share, each defined once.

Every user imports the constant from here. A TOML setting that a user may tune keeps its own
value in its file; where its default is one of these, the file says so and
tests/configs/test_tolerances.py checks that the two agree.
"""

CONTACT_M = 0.005
"""Contact: a hand vertex touches the object when its signed distance to the surface is at
most 5 mm (within 5 mm outside, or anywhere inside). Used by the metrics (contact area,
finger contact, strict region contact), the synthesis filters (`synth.filters.FilterConfig.
contact_m`), the generate screen ("thumb touching" and "opposed contacts": configs/screen.toml
`max_gap_m`, a user setting whose shipped value is this) and the import of external training
grasps (`train.external.CONTACT_WINDOW_M`, its outer bound)."""

CONTACT_INSIDE_M = 0.002
"""The inner bound of the external-grasp import's contact window: a thumb-pulp vertex at most
2 mm inside the object still counts as on it (`train.external.CONTACT_WINDOW_M`)."""
