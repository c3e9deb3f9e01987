"""Grasps: generating them (`generate`: sample, screen, refine, rank) and a generation run's
result (`result.GraspSet`), written to a run folder by `rundir` and measured by `measure`
(`folder.write_run_folder` does both, for the CLI and the Python API)."""
