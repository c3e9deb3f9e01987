"""Grasps: a generation run's result and the files it is written to (`result`, `write`), and
the grasp dataset format synthesis writes and training reads (`dataset`)."""
