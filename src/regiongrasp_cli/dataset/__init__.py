"""The grasp dataset format ("regiongrasp-grasps/1", `dataset.format`): what `regiongrasp
synth` and the ObMan / GRAB importers write and training reads. This package owns its
layout, its one writer and reader and their checks; it sits below the packages that make
or use datasets (synth, train, metrics)."""
