"""Grasps: generating them (`generate`: sample, screen, refine, rank) and a generation run's
result (`result.GraspSet`), written to a run folder by `rundir` and measured by `measure`."""
