"""ClosestSurface (tree and normals built once) against libigl's pseudonormal signed_distance
(`closest_surface` on a mesh): the same faces, points and signed distances bit for bit, normals
to the last bit of a float64, on small and large triangles, at corners, on edges and off them."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

from regiongrasp_cli.geometry.distance import ClosestSurface, closest_surface

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _queries(mesh: trimesh.Trimesh, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v, e = mesh.vertices, mesh.edges_unique
    mid = (v[e[:, 0]] + v[e[:, 1]]) / 2
    centre = mesh.bounds.mean(axis=0)
    return np.concatenate([
        v + rng.normal(scale=0.002, size=v.shape),  # near corners, both sides
        centre + (v - centre) * 1.05,  # outside each corner: the vertex normal decides
        centre + (mid - centre) * 1.03,  # outside each edge: the edge normal decides
        mesh.triangles_center + rng.normal(scale=0.001, size=mesh.triangles_center.shape),
        rng.uniform(mesh.bounds[0] - 0.01, mesh.bounds[1] + 0.01, size=(500, 3)),
    ])


@pytest.mark.parametrize("name", ["mug", "box", "big box", "bottle"])
def test_closest_surface_reuses_its_tree_with_libigls_values(name):
    if name == "big box":  # faces of double area > 1e-4 m^2: the barycentric branch
        mesh = trimesh.creation.box(extents=(0.3, 0.2, 0.1))
    else:
        mesh = trimesh.load(EXAMPLES / f"{name}.obj", force="mesh", process=False)
    q = _queries(mesh)
    sd, closest, normal = closest_surface(mesh, q)
    surface = ClosestSurface(mesh.vertices, mesh.faces)
    for _ in range(2):  # and again on the same trees
        sd2, closest2, normal2 = closest_surface(surface, q)
        np.testing.assert_array_equal(sd2, sd)
        np.testing.assert_array_equal(closest2, closest)
        np.testing.assert_allclose(normal2, normal, rtol=0, atol=4.5e-16)
    inside = closest_surface(surface, mesh.bounds.mean(axis=0)[None])[0]
    assert (inside < 0).all() if name != "mug" else True  # the mug's centre is in its cavity


def test_an_empty_query_gives_empty_arrays():
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    sd, closest, normal = ClosestSurface(box.vertices, box.faces).query(np.zeros((0, 3)))
    assert sd.shape == (0,) and closest.shape == (0, 3) and normal.shape == (0, 3)
