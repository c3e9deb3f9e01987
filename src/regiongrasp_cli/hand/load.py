"""Hand assets by name: the bundled open hand or a user's MANO model (above asset and mano)."""

from __future__ import annotations

import os

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.hand.asset import OPEN_HAND, HandAsset, read_asset


def load_hand(name: str = "open", mano_model: str | os.PathLike | None = None) -> HandAsset:
    """A hand asset by name: "open" (bundled) or "mano" (the user's MANO_RIGHT.pkl, from
    `mano_model` or the REGIONGRASP_MANO_MODEL environment variable; converted once to a
    cached npz)."""
    if name == "open":
        if not OPEN_HAND.is_file():
            raise InputError(
                f"the bundled open hand is missing ({OPEN_HAND}); rebuild it with "
                "tests/tools/build_open_hand.py (a developer script, needs anny)"
            )
        return read_asset(OPEN_HAND)
    if name == "mano":
        from regiongrasp_cli.hand.mano import load_mano

        path = mano_model or os.environ.get("REGIONGRASP_MANO_MODEL")
        if not path:
            raise InputError("the MANO hand needs --mano-model PATH (or REGIONGRASP_MANO_MODEL)")
        return load_mano(path)
    raise InputError(f"unknown hand {name!r}; choose 'open' or 'mano'")
