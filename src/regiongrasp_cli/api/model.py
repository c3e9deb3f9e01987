"""`load_model` and `Model.generate`: the network and hand layer loaded once, grasps on call.

`generate` takes the options of `regiongrasp generate` as keyword arguments, checks them with
the CLI's own checks (`grasps.batch.BatchOptions.check`) and runs the CLI's library call
(`grasps.generate.generate`) for one mesh and one region."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from regiongrasp_cli.api.result import Result
from regiongrasp_cli.errors import InputError

if TYPE_CHECKING:
    from regiongrasp_cli.grasps.generate import RegionRequest
    from regiongrasp_cli.grasps.sampler import GraspSampler
    from regiongrasp_cli.mesh.load import LoadedMesh

COMMAND = "python: regiongrasp_cli.api Model.generate"
"""What grasps.json records as the run's command."""


def load_model(weights: str | os.PathLike | None = None, *, hand: str = "open",
               mano_model: str | os.PathLike | None = None, device: str = "auto",
               threads: int | None = None) -> "Model":
    """Load the weights and their hand layer once; call `Model.generate` as often as needed.

    Args:
        weights: a `.safetensors` file (`regiongrasp train` writes them); None: the bundled ones.
        hand: "open" (bundled) or "mano" (the weights must have been trained for it).
        mano_model: MANO_RIGHT.pkl for hand="mano" (else REGIONGRASP_MANO_MODEL).
        device: "auto", "cpu" or "cuda".
        threads: torch's intra-op CPU threads, a process-wide setting (None leaves torch's;
            the CLI uses 1).

    Raises:
        InputError: a missing weights file, an unknown hand or device, weights trained for
            another hand, threads out of bounds.
    """
    from regiongrasp_cli.grasps.batch import BatchOptions
    from regiongrasp_cli.grasps.sampler import GraspSampler

    BatchOptions(weights=None if weights is None else Path(weights), hand=hand, threads=threads).check()
    if threads is not None:
        import torch

        torch.set_num_threads(threads)
    sampler = GraspSampler.load(weights, hand=hand, device=device,
                                mano_model=None if mano_model is None else str(mano_model))
    return Model(sampler)


class Model:
    """A loaded RegionGrasp-CVAE and hand layer (`load_model`). Holds no per-call state, so
    one model serves any number of meshes and regions."""

    def __init__(self, sampler: "GraspSampler") -> None:
        self.sampler = sampler

    @property
    def hand_id(self) -> str:
        """The hand model the weights drive (e.g. "open-hand-...")."""
        return self.sampler.asset.hand_id

    @property
    def device(self) -> str:
        return self.sampler.device

    def __repr__(self) -> str:
        version = self.sampler.metadata.get("version", "")
        return f"Model(hand={self.hand_id!r}, device={self.device!r}{f', weights={version!r}' if version else ''})"

    def generate(
        self,
        mesh: Any,
        *,
        center: Any = None,
        vertex: int | None = None,
        n: int = 20,
        seed: int = 0,
        region_size: int = 16,
        units: str = "m",
        oversample: int | None = None,
        reach_cm: float | None = None,
        refine: bool = False,
        refine_steps: int | None = None,
        top_k: int | None = None,
        hold: bool = False,
        metrics: str | None = None,
        simulate: bool | None = None,
        grip: bool | None = None,
    ) -> Result:
        """Sample `n` grasps whose thumb touches the region around `center` or `vertex`.

        Args:
            mesh: a mesh file path (OBJ, PLY, STL, OFF, GLB, GLTF), a `(vertices, faces)` pair
                ((V, 3) numbers, (F, 3) integer indices; faces None for a point cloud) or an
                object with `.vertices` and `.faces` (a `trimesh.Trimesh`).
            center: the region's centre (x, y, z) in the mesh's coordinates and units.
            vertex: the region's centre as a vertex index of the mesh (instead of `center`).
            n: grasps to return (`-n`); seed: `--seed`; region_size: `--region-size`;
            units: "m", "cm" or "mm", the mesh's units (`--units`).
            oversample, reach_cm, refine, refine_steps, top_k, hold, simulate, grip: as the CLI's options of
                the same names (`regiongrasp generate --help`); None takes the CLI's default.
            metrics: "quick" (the default), "full" (the default with top_k) or "none": what
                `Result.metrics` holds and the report `Result.write` writes.

        Returns:
            The K grasps (K = top_k or n) in the mesh's frame, with their metrics.

        Raises:
            InputError: a bad path or file, wrong array shapes, NaN vertices, a centre that is
                not 3 finite numbers or too far off the surface, a vertex index out of range,
                `n` or another option out of its bounds (`regiongrasp_cli.limits`).
        """
        from regiongrasp_cli.grasps.batch import BatchOptions
        from regiongrasp_cli.grasps.generate import generate

        options = BatchOptions(num_grasps=n, region_size=region_size, seed=seed, units=units, metrics=metrics,
                               simulate=simulate, grip=grip, refine=refine, refine_steps=refine_steps,
                               hold=hold, top_k=top_k, oversample=oversample, reach_cm=reach_cm, command=COMMAND)
        options.check()
        request = region_request(center, vertex)
        source = mesh_source(mesh, units)
        [(_, _, grasps)] = generate([source], [request], self.sampler, options.generate_options())
        metric_options = options.metric_options()
        rows = None
        if metric_options is not None:
            from regiongrasp_cli.grasps.rank import measure_grasps

            rows = measure_grasps(grasps, metric_options)
        return Result.of(grasps, metric_options, rows)


def region_request(center: Any, vertex: Any) -> "RegionRequest":
    """The region of `generate`'s `center` or `vertex`; InputError unless exactly one is a
    usable value."""
    from regiongrasp_cli.grasps.generate import RegionRequest

    if (center is None) == (vertex is None):
        raise InputError("give exactly one of center=(x, y, z) or vertex=INDEX")
    if vertex is not None:
        if isinstance(vertex, bool) or not isinstance(vertex, (int, np.integer)):
            raise InputError(f"vertex must be an integer vertex index, got {vertex!r}")
        return RegionRequest(point_index=int(vertex))
    try:
        values = np.asarray(center, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"center must be 3 numbers (x, y, z), got {center!r}") from None
    if values.shape != (3,):
        raise InputError(f"center must be 3 numbers (x, y, z), got shape {values.shape}")
    if not np.isfinite(values).all():
        raise InputError(f"center must be finite numbers, got {tuple(values.tolist())}")
    return RegionRequest(center=tuple(float(v) for v in values))


def mesh_source(mesh: Any, units: str) -> "Path | LoadedMesh":
    """A path for a file, else the arrays as a checked `mesh.load.LoadedMesh`."""
    from regiongrasp_cli.mesh.load import mesh_from_arrays

    if isinstance(mesh, (str, os.PathLike)):
        return Path(mesh)
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        return mesh_from_arrays(mesh[0], mesh[1], units=units)
    if hasattr(mesh, "vertices") and not isinstance(mesh, np.ndarray):
        return mesh_from_arrays(mesh.vertices, getattr(mesh, "faces", None), units=units)
    raise InputError(f"mesh must be a file path, a (vertices, faces) pair or an object with .vertices and .faces, "
                     f"got {type(mesh).__name__}")
