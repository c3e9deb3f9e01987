"""Geometric kernels shared by the whole package, each written once.

- distance: signed distance of points to a triangle mesh and inside tests (libigl);
- normals: area-weighted vertex normals (numpy, one mesh or a batch's subset; torch, batched);
- tangent: signed distance of points to the tangent plane of their nearest cloud point
  (numpy and torch twins);
- hull: convex hulls capped at a vertex count (the simulator's cost grows with hull size).

This package imports only numpy, scipy, libigl, torch and the package's errors and outputs
modules, never a part above it (metrics, grasps, objects, hand, view, synth, fitting), so
that every part can use it.
"""
