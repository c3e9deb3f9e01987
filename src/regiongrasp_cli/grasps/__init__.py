"""Grasps out: the result of a generation run and the files it is written to."""
