"""Reading a user's object: formats, scenes, point clouds, units and sanity checks."""

from regiongrasp_cli.mesh.load import SUPPORTED_SUFFIXES, UNIT_SCALE, LoadedMesh, load_mesh, mesh_from_arrays

__all__ = ["SUPPORTED_SUFFIXES", "UNIT_SCALE", "LoadedMesh", "load_mesh", "mesh_from_arrays"]
