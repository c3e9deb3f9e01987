"""The Python API: `regiongrasp generate` as calls, with the model loaded once.

    import regiongrasp_cli as rg

    model = rg.load_model()                                   # the bundled weights and open hand
    result = model.generate("mug.obj", center=(0, -0.04, 0.045), n=20, seed=0)
    result.hand_pose                                          # (K, 45) axis-angle, MANO layout
    result.metrics["cr"]                                      # (K,) per-grasp values
    result.write("mug-grasps")                                # the folder the CLI writes

A mesh is a file path, a `(vertices, faces)` pair of arrays (`faces` None: a point cloud) or
an object with `.vertices` and `.faces` (a `trimesh.Trimesh`). The same seed and options give
the same grasps as `regiongrasp generate` for the same mesh and region. Bad input raises
`regiongrasp_cli.errors.InputError` with the one-line message the CLI prints (it names the
matching CLI option); warnings (a centre off the surface, units) are `RegionGraspWarning`s.

Importing this package does not import torch; `load_model` does.
"""

from regiongrasp_cli.api.model import Model, load_model
from regiongrasp_cli.api.result import RegionInfo, Result

__all__ = ["Model", "RegionInfo", "Result", "load_model"]
