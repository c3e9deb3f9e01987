"""Write each run's folder on one background thread while the next run is being sampled.

A batch `generate` (several meshes or centres) spends about half of each run writing its
folder: OBJ and npz files, the quick metrics, viewer.html's region overlay. Most of that
work is numpy, scipy, zlib and file IO, which let go of the interpreter lock, as does torch
in the sampling of the next run, so the two overlap on a second core: ten meshes x 20
grasps took 4.2 s instead of 5.0 s here (wall, `import torch` included; the folders are the
same bytes but for timings). One thread keeps the folders in run order.

`BackgroundWriter(write)` is called like `write`; after a write fails, nothing more is
written and the next call (or `finish`) raises that error, so a batch stops at its first
failure as it would writing in line. As a context manager it waits for the writes queued
so far on a clean exit and drops the ones not started on an error (each folder is written
atomically: a write in progress finishes or leaves nothing).

Not for callers whose sampling and writing share state that is not thread-safe: `generate
--top-k` measures grasps (pybullet, on-disk caches) while it samples, so it writes in line.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable


class BackgroundWriter:
    """`write(*args)` run on one background thread, in call order, stopping at the first error."""

    def __init__(self, write: Callable[..., None]) -> None:
        self._write = write
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="regiongrasp-write")
        self._futures: list[Future] = []
        self._failed = False

    def _run(self, *args) -> None:
        if self._failed:  # an earlier write failed: the batch stops there
            return
        try:
            self._write(*args)
        except BaseException:
            self._failed = True
            raise

    def _raise_first_error(self) -> None:
        for future in self._futures:
            if future.done() and future.exception() is not None:
                raise future.exception()

    def __call__(self, *args) -> None:
        self._raise_first_error()
        self._futures.append(self._pool.submit(self._run, *args))

    def finish(self) -> None:
        """Wait for every queued write; raise the first error."""
        for future in self._futures:
            future.result()

    def __enter__(self) -> "BackgroundWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self.finish()
        finally:
            self._failed = self._failed or exc_type is not None
            self._pool.shutdown(wait=True, cancel_futures=True)
