"""Meshes that ship inside the installed pybullet package (`pybullet_data`), used in place.

Nothing here is copied into this repository: the files are read at run time from the
`pybullet_data` folder of the installed pybullet wheel, scaled to metres by the scale their
URDF gives. `PYBULLET_SOURCES` records, for each family, where its files come from and the
licence they are distributed under. Models in `pybullet_data` whose licence does not clearly
allow reuse are left out on purpose (listed in `EXCLUDED`).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regiongrasp_cli.errors import InputError, RegionGraspError


@dataclass(frozen=True)
class BundledSource:
    """One pybullet_data family: `urdf` (pattern with {i:03d} for indexed families), how many
    objects it has, where it comes from and its licence."""

    family: str
    urdf: str
    count: int
    source: str
    licence: str
    description: str


_PYBULLET = "pybullet 3.2.x wheel, folder pybullet_data (Bullet Physics, github.com/bulletphysics/bullet3, data/)"
_ZLIB = "zlib (the pybullet package licence, LICENSE.txt in pybullet's dist-info; no separate licence file for this model)"

PYBULLET_SOURCES: dict[str, BundledSource] = {
    s.family: s
    for s in (
        BundledSource("pb-mug", "objects/mug.urdf", 1, _PYBULLET + ", objects/mug.obj", _ZLIB,
                      "pybullet's mug (visual mesh objects/mug.obj, repaired to a closed solid)"),
        BundledSource("pb-random", "random_urdfs/{i:03d}/{i:03d}.urdf", 1000,
                      _PYBULLET + ", random_urdfs/NNN (procedurally generated objects of the Kuka diverse-object grasping environment)",
                      _ZLIB, "pybullet's 1000 random_urdfs objects, at their URDF scale (0.015)"),
        BundledSource("pb-domino", "domino/domino.urdf", 1, _PYBULLET + ", domino/",
                      "as stated in domino/license.txt: made by Erwin Coumans, free to use with a citation of PyBullet; package licence zlib",
                      "a domino tile (2.5 x 5 x 0.6 cm)"),
        BundledSource("pb-jenga", "jenga/jenga.urdf", 1, _PYBULLET + ", jenga/", _ZLIB,
                      "a wooden block at its URDF scale (15 x 5 x 3 cm)"),
        BundledSource("pb-lego", "lego/lego.urdf", 1, _PYBULLET + ", lego/", _ZLIB,
                      "a 2x2 toy brick at its URDF scale (3.2 x 3.2 x 2.3 cm), remeshed to close it"),
    )
}

EXCLUDED: dict[str, str] = {
    "duck.obj": "COLLADA sample duck (Sony Computer Entertainment, SCEA Shared Source License): not clearly reusable",
    "bunny.obj": "Stanford bunny: Stanford's terms ask for research use only, not an open licence",
    "teddy2_VHACD_CHs.obj": "origin and licence not recorded",
    "soccerball.obj, sphere_smooth.obj, cube.obj": "a sphere and a cube: the procedural ball and box families cover them",
}


def pybullet_data_dir() -> Path:
    """The installed `pybullet_data` folder; RegionGraspError if pybullet_data is missing."""
    try:
        import pybullet_data
    except ImportError:
        raise RegionGraspError("pybullet_data is not installed (it comes with the pybullet package)") from None
    return Path(pybullet_data.getDataPath())


def urdf_path(family: str, index: int) -> Path:
    src = PYBULLET_SOURCES.get(family)
    if src is None:
        raise InputError(f"unknown pybullet object family {family!r}; known: {', '.join(PYBULLET_SOURCES)}")
    if not 0 <= index < src.count:
        raise InputError(f"{family} has objects 0..{src.count - 1}, not {index}")
    return pybullet_data_dir() / src.urdf.format(i=index)


def parse_urdf_mesh(path: Path) -> tuple[Path, np.ndarray]:
    """The mesh file and (3,) scale of a single-link URDF: the visual mesh if there is one
    (closed surfaces we can repair), else the collision mesh."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RegionGraspError(f"cannot read {path}: {exc}") from None
    for tag in ("visual", "collision"):
        for element in root.iter(tag):
            mesh = element.find("geometry/mesh")
            if mesh is None or not mesh.get("filename"):
                continue
            scale = np.array([float(x) for x in mesh.get("scale", "1 1 1").split()], dtype=np.float64)
            if scale.size == 1:
                scale = np.repeat(scale, 3)
            return path.parent / mesh.get("filename"), scale
    raise RegionGraspError(f"{path} names no mesh")


def load_pybullet_mesh(family: str, index: int):
    """The raw mesh of a pybullet_data object in metres (URDF scale applied; not yet repaired)."""
    import trimesh

    urdf = urdf_path(family, index)
    if not urdf.is_file():
        raise RegionGraspError(f"{family}-{index:04d}: {urdf} is missing from this pybullet install")
    mesh_file, scale = parse_urdf_mesh(urdf)
    if not mesh_file.is_file():
        raise RegionGraspError(f"{family}-{index:04d}: {mesh_file} is missing from this pybullet install")
    mesh = trimesh.load(os.fspath(mesh_file), force="mesh", process=False)
    vertices = np.asarray(mesh.vertices, dtype=np.float64) * scale
    return trimesh.Trimesh(vertices=vertices, faces=np.asarray(mesh.faces), process=False)
