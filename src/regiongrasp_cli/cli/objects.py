"""`regiongrasp objects`: list the object library, export an object, build the geometry cache."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from regiongrasp_cli.cli._common import guarded, print_json
from regiongrasp_cli.cli._progress import Quiet, progress_bars

objects_app = typer.Typer(
    name="objects",
    help="The object library: procedural families and pybullet_data meshes, splits, geometry cache.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@objects_app.command("list")
@guarded
def list_cmd(
    *,
    split: Annotated[Optional[str], typer.Option("--split", "-s", help="List the object ids of this split: train, val, test or ood.")] = None,
    family: Annotated[Optional[str], typer.Option("--family", "-f", help="Only this family (with --split: its ids).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON on stdout.")] = False,
) -> None:
    """Show families (source, size range, objects per split) or, with --split, the object ids."""
    from regiongrasp_cli.objects.library import SPLITS, list_objects, manifest

    if split is not None:
        records = list_objects(split=split, family=family)
        if json_out:
            print_json([{"id": r.id, "family": r.family, "source": r.source, "split": r.split} for r in records])
        else:
            typer.echo("\n".join(r.id for r in records))
        return
    data = manifest()
    rows = []
    for name, fam in data["families"].items():
        if family is not None and name != family:
            continue
        counts = {s: 0 for s in SPLITS}
        for r in list_objects(family=name):
            counts[r.split] += 1
        rows.append({"family": name, **{k: fam[k] for k in ("source", "description", "licence")},
                     "size_range_m": fam.get("size_range_m"), "split_counts": counts})
    if family is not None and not rows:
        list_objects(family=family)  # raises the InputError naming the known families
    if json_out:
        print_json({"families": rows, "counts": data["counts"], "rules": data["rules"]})
        return
    from rich.console import Console
    from rich.table import Table

    console = Console()
    wide = console.width >= 120
    table = Table(title="regiongrasp object library (--json for descriptions and licences)", show_lines=False)
    for col in ("family", "source", "size (cm)", *SPLITS, *(("description",) if wide else ())):
        table.add_column(col, justify="right" if col in SPLITS else "left", no_wrap=col != "description")
    for row in rows:
        size = row["size_range_m"]
        size_text = f"{size[0] * 100:.0f}-{size[1] * 100:.0f}" if size else "-"
        table.add_row(row["family"], row["source"], size_text, *(str(row["split_counts"][s]) for s in SPLITS),
                      *((row["description"],) if wide else ()))
    console.print(table)
    console.print("totals: " + ", ".join(f"{s} {n}" for s, n in data["counts"].items()))
    console.print(f"ood = {data['rules']['ood']}")


@objects_app.command("export")
@guarded
def export_cmd(
    object_id: Annotated[str, typer.Argument(help="Object id, e.g. mug-0042, pb-random-0123 or hammer-0003@p2 (resting pose 2).")],
    out: Annotated[Path, typer.Argument(help="Mesh file to write: .obj, .ply, .stl, .glb or .off (metres).")],
    *,
    repaired: Annotated[bool, typer.Option("--repaired", help="Write the closed solid from the geometry cache (pybullet_data meshes are raw otherwise).")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace OUT if it exists.")] = False,
) -> None:
    """Write one library object to a mesh file in metres."""
    from regiongrasp_cli.objects.io import MESH_SUFFIXES
    from regiongrasp_cli.objects.library import get_object
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.outputs import check_output_file

    record = get_object(object_id)
    if out.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"OUT must end in one of {', '.join(MESH_SUFFIXES)}, got {out.name!r}")
    check_output_file(out, overwrite, option="OUT")
    from regiongrasp_cli.objects.io import export_mesh
    from regiongrasp_cli.objects.library import load_mesh

    if repaired:
        from regiongrasp_cli.objects.cache import object_geometry

        mesh = object_geometry(record.id).mesh
    else:
        mesh = load_mesh(record.id)
    export_mesh(mesh, out)
    typer.echo(f"wrote {out} ({record.id}, {len(mesh.faces)} faces, {record.split} split)", err=True)


@objects_app.command("cache")
@guarded
def cache_cmd(
    *,
    split: Annotated[Optional[str], typer.Option("--split", "-s", help="Build the cache for this split: train, val, test or ood.")] = None,
    object_ids: Annotated[Optional[list[str]], typer.Option("--id", help="Build the cache for this object id (repeatable).")] = None,
    limit: Annotated[Optional[int], typer.Option("--limit", help="Only the first N objects of the split.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print each object's cache folder as JSON on stdout.")] = False,
    quiet: Quiet = False,
) -> None:
    """Build (or find) the per-object geometry cache: closed mesh, 2048-point sample, signed
    distance grid and convex parts, under the user cache folder."""
    from regiongrasp_cli.errors import InputError
    from regiongrasp_cli.objects.library import get_object, list_objects

    if (split is None) == (not object_ids):
        raise InputError("give either --split or one or more --id")
    if limit is not None and limit <= 0:
        raise InputError(f"--limit must be positive, got {limit}")
    ids = [get_object(i).id for i in object_ids] if object_ids else [r.id for r in list_objects(split=split)]
    ids = ids[:limit] if limit else ids

    from regiongrasp_cli.objects.cache import build_objects, objects_cache_dir

    with progress_bars(quiet) as bars:
        bars("caching", 0, len(ids))
        done = iter(range(1, len(ids) + 1))
        folders = build_objects(ids, progress=(lambda oid: bars("caching", next(done), len(ids), oid)) if bars else None)
    if json_out:
        print_json({oid: str(f) for oid, f in zip(ids, folders)})
    typer.echo(f"cached {len(ids)} objects under {objects_cache_dir()}", err=True)


@objects_app.command("manifest")
@guarded
def manifest_cmd(
    *,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Write the manifest JSON here instead of stdout.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
) -> None:
    """Print the full library manifest (families, split rules, every id per split) as JSON."""
    from regiongrasp_cli.objects.library import manifest_json

    if out is None:
        typer.echo(manifest_json(), nl=False)
        return
    from regiongrasp_cli.outputs import atomic_write_bytes, check_output_file

    check_output_file(out, overwrite)
    atomic_write_bytes(out, manifest_json().encode("utf-8"))
    typer.echo(f"wrote {out}", err=True)
