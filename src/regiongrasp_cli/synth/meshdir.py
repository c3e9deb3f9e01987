"""A folder of a user's own meshes as the synthesiser's objects (`regiongrasp synth --mesh-dir`).

Each mesh file in the folder (OBJ, PLY, STL, OFF, GLB, GLTF; not in subfolders; other files,
such as an OBJ's .mtl, are left alone) is one object, its id the file's stem. Its geometry
is built as the object library's is (`objects.cache.geometry`: repaired into one closed
solid, 2048-point sample, signed-distance grid, convex parts; cached under the user cache
folder by the mesh's content), and its solid is copied into the dataset as
`meshes/<id>.obj`, listed in the manifest's "objects", so that training and `metrics` read
the surface the grasps were made on.

Bad meshes are refused, not skipped: every file is read and checked when the run is planned,
and every mesh of the shard is made a solid before the first grasp is synthesised; the first
that fails stops the run with one line naming the file, before anything is written. (A
dataset quietly short of an object is worse than a rerun without the file.)
"""

from __future__ import annotations

from pathlib import Path

from regiongrasp_cli.errors import InputError

MESHES = "meshes"  # the dataset's subfolder of object solids
MAX_ID_CHARS = 64  # the dataset's object_id column is <U64


def _naming(path: Path, exc: InputError) -> InputError:
    """`exc` with the file named, where its message does not name it yet."""
    text = str(exc)
    return InputError(text if path.name in text else f"{path.name}: {text}")


def mesh_files(folder: str | Path, units: str = "m") -> dict[str, Path]:
    """{object id: file} of the mesh files in `folder`, in id order, each read and checked
    (a triangle mesh, not a point cloud, within the loader's bounds). InputError (one line,
    naming the file) for a folder without meshes, two files with one stem, a stem that is no
    usable id, or a file that is not a usable mesh."""
    from regiongrasp_cli.mesh.load import SUPPORTED_SUFFIXES, load_mesh

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"--mesh-dir {folder} is not a folder")
    found: dict[str, Path] = {}
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or path.suffix.lower() not in SUPPORTED_SUFFIXES or path.is_dir():
            continue
        oid = path.stem
        if oid in found:
            raise InputError(f"--mesh-dir {folder}: {found[oid].name} and {path.name} would both be object {oid!r}")
        if "@" in oid or len(oid) > MAX_ID_CHARS or not oid.strip():
            raise InputError(f"{path.name}: the file name is the object id; it must be 1-{MAX_ID_CHARS} characters "
                             "without '@' (which marks resting poses)")
        try:
            load_mesh(path, units).require_surface("synthesis")
        except InputError as exc:
            raise _naming(path, exc) from None
        found[oid] = path
    if not found:
        raise InputError(f"--mesh-dir {folder} holds no mesh files ({', '.join(SUPPORTED_SUFFIXES)})")
    return found


class MeshDir:
    """The objects of one folder for `synth.run.run_synth`: `geometry(id)` as the library's
    (`synth.library.object_geometry`), ids `<stem>` and, with resting poses, `<stem>@p<K>`."""

    def __init__(self, files: dict[str, Path], units: str = "m") -> None:
        self.files, self.units = dict(files), units

    def _mesh(self, object_id: str):
        """The object's surface in metres (a posed id: in its resting pose, `objects.poses`)."""
        from regiongrasp_cli.mesh.load import load_mesh
        from regiongrasp_cli.objects.library import split_pose

        base, pose = split_pose(object_id)
        path = self.files[base]
        mesh = load_mesh(path, self.units).trimesh
        if pose is None:
            return mesh
        from regiongrasp_cli.objects.poses import pose_seed, rest_pose

        return rest_pose(mesh, pose_seed(base, pose))

    def cached(self, object_id: str):
        """The object's `objects.cache.ObjectGeometry`, built on first use."""
        from regiongrasp_cli.objects.cache import geometry
        from regiongrasp_cli.objects.library import split_pose

        path = self.files[split_pose(object_id)[0]]
        try:
            return geometry(self._mesh(object_id), path.name)
        except InputError as exc:
            raise _naming(path, exc) from None

    def geometry(self, object_id: str):
        """(mesh, convex parts, sdf grid) of the object, as `synth.run.run_synth` takes them."""
        geo = self.cached(object_id)
        return geo.mesh, list(geo.convex), geo.sdf

    def prepare(self, object_ids: list[str], out: str | Path, progress=None) -> None:
        """Build every object's geometry (the first failure raises before anything is written),
        then copy each solid to `out/meshes/<id>.obj`. A solid already there must be the same:
        a mesh file changed since the dataset was started is refused. progress(done, total)
        after each object."""
        from regiongrasp_cli.outputs import atomic_write_bytes

        solids = {}
        for n, oid in enumerate(object_ids):
            solids[oid] = (self.cached(oid).folder / "mesh.obj").read_bytes()
            if progress is not None:
                progress(n + 1, len(object_ids))
        target = Path(out) / MESHES
        for oid, data in solids.items():
            path = target / f"{oid}.obj"
            if path.is_file():
                if path.read_bytes() != data:
                    raise InputError(f"{self.files[oid.partition('@')[0]].name} changed since {out} was started "
                                     f"({path} differs); use a new --out")
                continue
            target.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(path, data)


def manifest_objects(out: str | Path) -> dict:
    """The manifest's "objects" of a dataset made from a mesh folder: {id: "meshes/<id>.obj"}
    for every solid copied so far (all shards')."""
    folder = Path(out) / MESHES
    return {"objects": {p.stem: f"{MESHES}/{p.name}" for p in sorted(folder.glob("*.obj"))}}
