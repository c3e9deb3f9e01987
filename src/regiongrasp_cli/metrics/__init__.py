"""Grasp quality and diversity metrics: pure functions over arrays, per grasp and per run.

Shape letters: V hand vertices, F hand faces, F' sealed hand faces, N object points, P region
points, n vertex-set size, K grasps. Everything is in metres on input; each metric states its
reported unit (cm, cm^2, cm^3, mm). Signed distance is NEGATIVE INSIDE the object.

Definitions (the same text is written into every report):
- CR (condition hit rate, the paper's): each thumb-pulp vertex picks its nearest point of the
  resampled object cloud; CR = |unique picked points in the region| / |unique picked points|.
- Region contact (strict): some thumb-pulp vertex has signed distance <= 5 mm (outside within
  5 mm, or inside) AND its nearest cloud point is in the region.
- Contact: a hand vertex is in contact when its signed distance to the object surface is
  <= 5 mm (within 5 mm outside, or anywhere inside).
- CA (contact area, cm^2): the area of hand surface in contact, each triangle of the open
  hand mesh (`faces`, not the wrist cap) giving one third of its area to each of its three
  vertices; CA = sum of the vertex areas of the vertices in contact.
- Per-finger contact: any vertex of that finger's vertex group is in contact.
- IV (interpenetration volume, cm^3): cell centres of a 1 mm grid (anchored at the object's
  bounding-box corner) inside the intersection of the two bounding boxes, counted when
  inside both the sealed hand and the object (fast winding number > 0.5); volume = count x
  1 mm^3.
- Penetration depth (cm): the deepest hand vertex inside the object, max(0, -min signed
  distance).
"""

from regiongrasp_cli.metrics.contact import (
    condition_ratio,
    contact_area,
    finger_contact,
    region_contact,
    vertex_areas,
)
from regiongrasp_cli.metrics.diversity import ClusterDiversity, DivDist, cluster_diversity, div_dist
from regiongrasp_cli.metrics.geometry import ObjectGeometry
from regiongrasp_cli.metrics.penetration import (
    ObjectOccupancy,
    interpenetration_volume,
    interpenetration_volume_naive,
    penetration_depth,
)

__all__ = [
    "ClusterDiversity",
    "DivDist",
    "ObjectGeometry",
    "ObjectOccupancy",
    "cluster_diversity",
    "condition_ratio",
    "contact_area",
    "div_dist",
    "finger_contact",
    "interpenetration_volume",
    "interpenetration_volume_naive",
    "penetration_depth",
    "region_contact",
    "vertex_areas",
]
