"""Does a grasp hold: pybullet displacement tests and analytic force closure.

- `simulate`: the ObMan displacement test (static hand) and its six-direction variant;
- `closure`: contacts of a posed hand and the Ferrari-Canny epsilon (force closure);
- `grip`: the grip test, an articulated squeezing hand under gravity from six directions.
"""

from regiongrasp_cli.physics.simulate import (
    SimResult,
    SimSettings,
    Simulator,
    StrictSimResult,
    free_fall_distance,
    get_simulator,
)

__all__ = ["SimResult", "SimSettings", "Simulator", "StrictSimResult", "free_fall_distance", "get_simulator"]
