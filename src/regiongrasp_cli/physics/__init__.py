"""Physics simulation of grasps with pybullet: the ObMan displacement test and a stricter one."""

from regiongrasp_cli.physics.simulate import (
    SimResult,
    SimSettings,
    Simulator,
    StrictSimResult,
    free_fall_distance,
    get_simulator,
)

__all__ = ["SimResult", "SimSettings", "Simulator", "StrictSimResult", "free_fall_distance", "get_simulator"]
