"""Grasp synthesis: the optimisation-based data engine behind `regiongrasp synth`.

Pipeline: the object as a `fitting.scene.Scene` (SDF grid, 2048-point sample, targets) ->
`init` (thumb pulp over a target point, palm towards the object, grasp-type pre-shapes) ->
`fitting.optimise` (batched Adam over rotation, translation and joint angles on the
`fitting.energies`) -> `filters` (exact re-measurement and acceptance, values kept), per
object in `synthesise`; `run` drives the objects (shards, resume), written in the
"regiongrasp-grasps/1" format of `dataset.format`. `library` lists the objects; `job` is one
`regiongrasp synth` run from its options (checked, planned on the library's objects, run).
"""

from regiongrasp_cli.dataset.format import FORMAT, read_grasp_dataset

__all__ = ["FORMAT", "read_grasp_dataset"]
