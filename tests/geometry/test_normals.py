"""The three vertex-normal kernels agree with each other (and the torch one with its plain twin)."""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from regiongrasp_cli.geometry.normals import vertex_normals, vertex_normals_at, vertex_normals_torch

from tests.geometry.reference import vertex_normals_reference


def _posed_spheres(count: int = 3):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    rng = np.random.default_rng(0)
    v = np.asarray(sphere.vertices)[None] * rng.uniform(0.8, 1.2, (count, 1, 3))  # ellipsoids
    return v, np.asarray(sphere.faces)


def test_the_numpy_kernels_agree():
    v, f = _posed_spheres()
    ids = np.array([0, 5, 17, 100, 641])
    batch = vertex_normals_at(v, f, ids)
    for m in range(len(v)):
        np.testing.assert_allclose(batch[m], vertex_normals(v[m], f)[ids], atol=1e-12)


def test_torch_kernel_equals_numpy_and_its_reference():
    v, f = _posed_spheres()
    t = vertex_normals_torch(torch.tensor(v), torch.tensor(f))
    ref = vertex_normals_reference(torch.tensor(v), torch.tensor(f))
    assert torch.allclose(t, ref, atol=1e-12)
    for m in range(len(v)):
        np.testing.assert_allclose(t[m].numpy(), vertex_normals(v[m], f), atol=1e-12)


def test_normals_point_outward_and_are_zero_where_undefined():
    v, f = _posed_spheres(1)
    n = vertex_normals(v[0], f)
    assert (np.einsum("ij,ij->i", n, v[0]) > 0).all()
    lone = vertex_normals(np.vstack([v[0], [[1.0, 0, 0]]]), f)  # a vertex on no face
    assert np.array_equal(lone[-1], np.zeros(3))
