"""The MANO skeleton every hand asset uses: joint order, parents, fingers, fingertip order.

Joint order (MANO's): 0 wrist, 1-3 index, 4-6 middle, 7-9 little, 10-12 ring, 13-15 thumb;
within a finger the order is proximal to distal (MCP, PIP, DIP; for the thumb CMC, MCP, IP).
The 21-joint output appends five fingertip vertices in the order thumb, index, middle, ring,
little (joints 16-20, as smplx's MANO layer does).
"""

from __future__ import annotations

JOINT_NAMES: tuple[str, ...] = (
    "wrist",
    "index1", "index2", "index3",
    "middle1", "middle2", "middle3",
    "little1", "little2", "little3",
    "ring1", "ring2", "ring3",
    "thumb1", "thumb2", "thumb3",
)
PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)
NUM_JOINTS = 16

# Finger name -> its three joints, proximal to distal.
FINGER_JOINTS: dict[str, tuple[int, int, int]] = {
    "thumb": (13, 14, 15),
    "index": (1, 2, 3),
    "middle": (4, 5, 6),
    "ring": (10, 11, 12),
    "little": (7, 8, 9),
}
# Fingertip order of joints 16-20.
TIP_ORDER: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
JOINT_NAMES_21: tuple[str, ...] = JOINT_NAMES + tuple(f"{f}_tip" for f in TIP_ORDER)


def finger_of_joint(joint: int) -> str | None:
    """The finger a joint belongs to, or None for the wrist."""
    for name, joints in FINGER_JOINTS.items():
        if joint in joints:
            return name
    return None
