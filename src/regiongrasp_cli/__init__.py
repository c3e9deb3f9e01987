"""regiongrasp: region-controllable hand grasp generation.

The package folders follow the pipeline:

    mesh/     read a user's mesh, units and sanity checks
    points/   resample the surface, FPS + kNN patches, the condition region
    model/    the RegionGrasp-CVAE networks
    hand/     the MANO-structured hand layer and the bundled open hand
    grasps/   generation end to end and the output files
    metrics/  grasp quality measures

Shape letters used in every docstring:

    B  batch            N  object points (2048)     G  patches (128)
    S  points a patch (32)   R  region patches (16)  V  hand vertices
    J  hand joints (16, or 21 with fingertips)   F  faces
"""

__version__ = "0.1.0"
