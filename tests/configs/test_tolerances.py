"""The settings that repeat a shared tolerance (tolerances.py) ship with its value."""

from __future__ import annotations

from regiongrasp_cli.grasps.screen import ScreenConfig
from regiongrasp_cli.metrics.contact import contact_area
from regiongrasp_cli.synth.filters import FilterConfig
from regiongrasp_cli.tolerances import CONTACT_INSIDE_M, CONTACT_M
from regiongrasp_cli.train.external import CONTACT_WINDOW_M


def test_contact_tolerance_is_the_same_everywhere():
    assert ScreenConfig().max_gap_m == CONTACT_M
    assert FilterConfig().contact_m == CONTACT_M
    assert CONTACT_WINDOW_M == (-CONTACT_INSIDE_M, CONTACT_M)
    assert contact_area.__defaults__ == (CONTACT_M,)
