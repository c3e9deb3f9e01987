"""Grasp synthesis: the optimisation-based data engine behind `regiongrasp synth`.

Pipeline, one module each: `scene` (object -> SDF grid, 2048-point sample, targets) ->
`init` (thumb pulp over a target point, palm towards the object, grasp-type pre-shapes) ->
`optimise` (batched Adam over rotation, translation and joint angles on the `energies`) ->
`filters` (exact re-measurement and acceptance, values kept) -> `run` (objects, shards,
resume), written in the "regiongrasp-grasps/1" format of `grasps.dataset`. `job`: one
`regiongrasp synth` run from its options (checked, planned on the library's objects, run).
"""

from regiongrasp_cli.grasps.dataset import FORMAT, read_grasp_dataset

__all__ = ["FORMAT", "read_grasp_dataset"]
