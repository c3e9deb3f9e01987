"""Where the synthesiser gets objects: the object library (`regiongrasp_cli.objects`).

`object_ids(split)` lists a split's ids in the library's fixed order; `object_geometry(id)`
gives the object's mesh (repaired, metres, its own frame), its convex parts for pybullet
and its signed-distance grid, all from the objects package's per-object cache.
"""

from __future__ import annotations


def object_ids(split: str) -> list[str]:
    """Ids of the library objects in `split` (train, val, test, ood), families interleaved
    round-robin (first object of each family, then the second of each, ...) so that the
    first K ids span the families; within a family, library order. Deterministic."""
    from regiongrasp_cli.objects.library import list_objects

    by_family: dict[str, list[str]] = {}
    for r in list_objects(split):
        by_family.setdefault(r.family, []).append(r.id)
    out: list[str] = []
    lists = list(by_family.values())
    for i in range(max((len(v) for v in lists), default=0)):
        out.extend(v[i] for v in lists if i < len(v))
    return out


def object_geometry(object_id: str):
    """(mesh: trimesh.Trimesh, parts: list of convex trimesh parts, sdf: objects.sdf.SDFGrid)
    for a library id."""
    from regiongrasp_cli.objects.cache import object_geometry as cached

    geo = cached(object_id)
    return geo.mesh, list(geo.convex), geo.sdf


def object_mesh(object_id: str):
    """The library object's mesh (for rendering)."""
    return object_geometry(object_id)[0]
