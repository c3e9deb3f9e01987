"""The object-centric model frame (the paper's): metres, the resampled points' mean at the origin.

    model = file * scale - offset        file = (model + offset) / scale

Only a translation and a unit scale: directions (normals, rotations) are the same in both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ObjectFrame:
    """offset : (3,) metres, the mean of the resampled points in the mesh frame;
    scale : file units -> metres."""

    offset: np.ndarray
    scale: float = 1.0

    @classmethod
    def from_points(cls, points_m: np.ndarray, scale: float = 1.0) -> "ObjectFrame":
        return cls(offset=np.asarray(points_m, dtype=np.float64).mean(axis=0), scale=float(scale))

    def to_model(self, x_file: np.ndarray) -> np.ndarray:
        """(..., 3) file coordinates -> model frame (metres, centred)."""
        return np.asarray(x_file, dtype=np.float64) * self.scale - self.offset

    def to_file(self, x_model: np.ndarray) -> np.ndarray:
        """(..., 3) model frame -> the input file's own coordinates and units."""
        return (np.asarray(x_model, dtype=np.float64) + self.offset) / self.scale
