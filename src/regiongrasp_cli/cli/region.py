"""`regiongrasp region`: resample a mesh, choose the condition region, write it as a coloured PLY."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, parse_vector, print_json
from regiongrasp_cli.colors import ANCHOR_RGB8, OBJECT_RGB8, REGION_RGB8



@guarded
def region(
    mesh: Annotated[Path, typer.Argument(help="Object mesh: OBJ, PLY, STL, OFF, GLB or GLTF (a PLY point cloud works too).")],
    *,
    center: Annotated[Optional[str], typer.Option("--center", "-c", help="Region centre 'x,y,z' in the mesh's coordinates and units; snapped to the surface.")] = None,
    point_index: Annotated[Optional[int], typer.Option("--point-index", "-p", help="Region centre as a vertex index of the input mesh.")] = None,
    region_size: Annotated[int, typer.Option("--region-size", "-r", help="Number of patches (of 128) in the region.")] = 16,
    num_points: Annotated[int, typer.Option("--num-points", help="Surface points to resample.")] = 2048,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the surface resampling.")] = 0,
    units: Annotated[str, typer.Option("--units", help="Units of the mesh file: m, cm or mm.")] = "m",
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="PLY file to write (default: MESH_STEM.region.ply here).")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the region as JSON on stdout.")] = False,
) -> None:
    """Show which part of the object a centre selects: write the resampled cloud with the
    region coloured and print its centre, point count and patch ids."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.mesh.load import UNIT_SCALE
    from regiongrasp_cli.outputs import check_output_file

    if units not in UNIT_SCALE:
        raise InputError(f"--units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    centre = parse_vector(center, "--center") if center is not None else None
    if (centre is None) == (point_index is None):
        raise InputError("give exactly one of --center or --point-index")
    if num_points <= 0:
        raise InputError(f"--num-points must be positive, got {num_points}")
    if region_size <= 0:
        raise InputError(f"--region-size must be positive, got {region_size}")
    out = check_output_file(out if out is not None else Path(f"{mesh.stem}.region.ply"), overwrite)

    import numpy as np

    from regiongrasp_cli.outputs import atomic_write_bytes, point_cloud_ply
    from regiongrasp_cli.points.prepare import prepare_object
    from regiongrasp_cli.points.region import select_region

    obj = prepare_object(mesh, units=units, num_points=num_points, seed=seed)
    reg = select_region(obj, center=centre, point_index=point_index, region_size=region_size)

    colors = np.tile(np.array(OBJECT_RGB8, dtype=np.uint8), (num_points, 1))
    colors[reg.point_ids] = REGION_RGB8
    colors[reg.anchor_index] = ANCHOR_RGB8
    points_file = obj.sample.points / obj.mesh.scale
    atomic_write_bytes(out, point_cloud_ply(points_file, obj.sample.normals, colors))

    result = {
        "mesh": str(mesh),
        "units": units,
        "num_points": num_points,
        "seed": seed,
        "requested_center": (reg.requested / obj.mesh.scale).round(6).tolist(),
        "center": (reg.center / obj.mesh.scale).round(6).tolist(),
        "center_point_id": reg.anchor_index,
        "off_surface": round(reg.off_surface / obj.mesh.scale, 6),
        "region_size": region_size,
        "patch_ids": reg.patch_ids.tolist(),
        "num_region_points": int(len(reg.point_ids)),
        "ply": str(out),
    }
    if json_out:
        print_json(result)
        return
    from rich.console import Console

    console = Console()
    console.print(f"[bold]region[/bold] of {mesh.name} ({num_points} points, {region_size} of {len(obj.center_idx)} patches)")
    console.print(f"  centre      {', '.join(f'{v:.5g}' for v in result['center'])} {units}  (resampled point {reg.anchor_index}; the request was {result['off_surface']:.3g} {units} off the surface)")
    console.print(f"  points      {result['num_region_points']}")
    console.print(f"  patch ids   {' '.join(map(str, result['patch_ids']))}")
    typer.echo(f"wrote {out}", err=True)
