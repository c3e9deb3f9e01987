"""regiongrasp: region-controllable hand grasp generation.

The package folders follow the pipeline; each imports only those below it
(docs/architecture.md draws it; tests/architecture checks it):

    cli/          the Typer commands, thin over the library
    api/          the Python API: load_model(), Model.generate(), Result.write()
    experiments/  drivers: the benchmark, scoring folders and grasp datasets
    grasps/       generate end to end: sampler, screen, refine, rank, batches
    synth/        the grasp synthesiser (training data)   train/  training, pretraining
    fitting/      hand fitting shared by synth and --refine   model/  the CVAE networks
    metrics/      grasp quality measures    view/  viewer, contact sheets
    rundir/       the generate run folder   dataset/  the grasp dataset format
    physics/      pybullet tests, force closure
    points/       resample the surface, FPS + kNN patches, the condition region
    objects/      the procedural object library and its cache
    hand/         the MANO-structured hand layer and the bundled open hand
    mesh/         read a user's mesh       ops/  tensor ops
    configs/      TOML settings and their codec; errors, outputs, resources: basics

Shape letters used in every docstring:

    B  batch            N  object points (2048)     G  patches (128)
    S  points a patch (32)   R  region patches (16)  V  hand vertices
    J  hand joints (16, or 21 with fingertips)   F  faces

Python API (`regiongrasp_cli.api`, re-exported here; imported on first use, so that
`import regiongrasp_cli` and `regiongrasp --help` stay free of numpy and torch):

    import regiongrasp_cli as rg
    result = rg.load_model().generate("mug.obj", center=(0, -0.04, 0.045), n=20)
    result.write("mug-grasps")
"""

__version__ = "0.1.0"

_API = ("load_model", "Model", "Result", "RegionInfo")
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        from regiongrasp_cli import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
