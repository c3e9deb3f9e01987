"""The MANO-structured hand layer: assets (bundled open hand, a user's MANO), LBS, vertex sets.

    from regiongrasp_cli.hand import HandAsset, HandModel, HandOutput, load_hand
    asset = load_hand("open")
    out = HandModel(asset)(global_orient=go, hand_pose=hp, betas=b, transl=t)

The open hand's frame (metres): origin at the wrist joint, fingers along +x, palm facing +y,
thumb on the +z side (a right hand); flexion is a positive rotation about each joint's
flexion axis (close to +z for the four fingers). See `derive` and the
build script `tests/tools/build_open_hand.py`.
"""

from regiongrasp_cli.hand.asset import HandAsset
from regiongrasp_cli.hand.load import load_hand
from regiongrasp_cli.hand.model import HandModel, HandOutput

__all__ = ["HandAsset", "HandModel", "HandOutput", "load_hand"]
