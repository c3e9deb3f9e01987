"""`regiongrasp region`: resample a mesh, choose the condition region, write it as a coloured PLY."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, parse_vector, print_json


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
    reach_cm: Annotated[Optional[float], typer.Option("--reach-cm", metavar="CM", help="As generate's --reach-cm: on an object reaching farther than CM from the centre, resample only the surface within CM of it (0: the whole object). [default: 15]", show_default=False)] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the region as JSON on stdout.")] = False,
) -> None:
    """Show which part of the object a centre selects: write the resampled cloud with the
    region coloured and print its centre, point count and patch ids."""
    from regiongrasp_cli.points.region_cloud import write_region_cloud

    centre = parse_vector(center, "--center") if center is not None else None
    cloud = write_region_cloud(mesh, out, center=centre, point_index=point_index, region_size=region_size,
                               num_points=num_points, seed=seed, units=units, overwrite=overwrite,
                               reach_m=None if reach_cm is None else reach_cm / 100.0)
    result = cloud.info
    if json_out:
        print_json(result)
        return
    from rich.console import Console

    console = Console()
    console.print(f"[bold]region[/bold] of {mesh.name} ({num_points} points, {region_size} of {cloud.num_patches} patches)")
    console.print(f"  centre      {', '.join(f'{v:.5g}' for v in result['center'])} {units}  (resampled point {result['center_point_id']}; the request was {result['off_surface']:.3g} {units} off the surface)")
    console.print(f"  points      {result['num_region_points']}")
    console.print(f"  patch ids   {' '.join(map(str, result['patch_ids']))}")
    typer.echo(f"wrote {result['ply']}", err=True)
