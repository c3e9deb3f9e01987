"""The object library: every object's stable id, source, licence and split; list and get.

Ids are `<family>-<NNNN>`: for a procedural family NNNN is the seed (`mug-0042`), for a
pybullet_data family the index of its file (`pb-random-0123`; single models are `-0000`).
Any id may carry a resting-pose suffix `@p<K>` (`hammer-0003@p2`): the same object set down
in one of its stable poses on a plane and turned about the vertical, chosen by pose seed K
(`objects.poses`). A posed object has its base object's split and licence; posed ids are
not listed (`list_objects`, the manifest) but load everywhere an id does.

Splits (stable, disjoint):

- `ood`: every object of the held-out families `OOD_FAMILIES` (never in train/val/test):
  camera, bowl, toy and the tool family `wrench` (a flat tool whose head is jaws
  and a ring, unlike any trained shape; hammer, screwdriver, brush and spatula stay in
  training, so held-out evaluation asks whether "tool" grasps carry over to a new head);
- otherwise a hash of the id alone decides: sha256(id) mod 1000 < 800 -> `train`,
  < 900 -> `val`, else `test`. Adding objects never moves an existing one; single
  pybullet models (`pb-mug`, ...) are always `test`.

`LIBRARY_SEEDS` procedural objects per family are listed (any seed can still be made).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from functools import lru_cache

from regiongrasp_cli.errors import InputError
from regiongrasp_cli.limits import MAX_SEED

SPLITS = ("train", "val", "test", "ood")
LIBRARY_SEEDS = 250
OOD_FAMILIES = ("camera", "bowl", "toy", "wrench")
PROCEDURAL_LICENCE = "CC0-1.0 meshes made by regiongrasp's own generator (code Apache-2.0)"
MANIFEST_VERSION = 1


@dataclass(frozen=True)
class ObjectRecord:
    """One library object: id, family, index (seed or file index), source kind
    ("procedural" or "pybullet_data"), split, licence and resting-pose seed (None: the
    object as its family or file makes it)."""

    id: str
    family: str
    index: int
    source: str
    split: str
    licence: str
    pose: int | None = None

    @property
    def base_id(self) -> str:
        """The id without its pose suffix."""
        return make_id(self.family, self.index)


def split_of(object_id: str, family: str, single: bool = False) -> str:
    """The split an object belongs to (see module docstring)."""
    if family in OOD_FAMILIES:
        return "ood"
    if single:
        return "test"
    bucket = int.from_bytes(hashlib.sha256(object_id.encode("utf-8")).digest()[:8], "big") % 1000
    return "train" if bucket < 800 else "val" if bucket < 900 else "test"


def _number(text: str, object_id: str, what: str) -> int:
    """An id's ASCII decimal `text` as an int within 0..MAX_SEED (it seeds a generator)."""
    if len(text) > len(str(MAX_SEED)) or int(text) > MAX_SEED:
        raise InputError(f"bad object id {object_id[:60]!r}: the {what} must be 0..{MAX_SEED}")
    return int(text)


def parse_id(object_id: str) -> tuple[str, int]:
    """'mug-0042' -> ('mug', 42); InputError on anything else (a number past MAX_SEED too)."""
    family, sep, number = object_id.rpartition("-")
    if not sep or not family or not (number.isascii() and number.isdigit()):
        raise InputError(f"bad object id {object_id[:60]!r}: expected <family>-<number>, e.g. mug-0042")
    return family, _number(number, object_id, "number")


def make_id(family: str, index: int) -> str:
    return f"{family}-{index:04d}"


POSE_MARK = "@p"


def split_pose(object_id: str) -> tuple[str, int | None]:
    """'hammer-0003@p2' -> ('hammer-0003', 2); 'hammer-0003' -> ('hammer-0003', None)."""
    base, sep, pose = object_id.partition("@")
    if not sep:
        return object_id, None
    if not pose.startswith("p") or not (pose[1:].isascii() and pose[1:].isdigit()):
        raise InputError(f"bad object id {object_id[:60]!r}: a pose suffix is @p<number>, e.g. hammer-0003@p2")
    return base, _number(pose[1:], object_id, "pose number")


def _family_tables():
    from regiongrasp_cli.objects.bundled import PYBULLET_SOURCES
    from regiongrasp_cli.objects.families import FAMILIES

    return FAMILIES, PYBULLET_SOURCES


def _record(family: str, index: int) -> ObjectRecord:
    FAMILIES, PYBULLET = _family_tables()
    oid = make_id(family, index)
    if family in FAMILIES:
        return ObjectRecord(oid, family, index, "procedural", split_of(oid, family), PROCEDURAL_LICENCE)
    src = PYBULLET[family]
    return ObjectRecord(oid, family, index, "pybullet_data", split_of(oid, family, single=src.count == 1), src.licence)


@lru_cache(maxsize=1)
def _all_records() -> tuple[ObjectRecord, ...]:
    FAMILIES, PYBULLET = _family_tables()
    out = [_record(f, s) for f in FAMILIES for s in range(LIBRARY_SEEDS)]
    out += [_record(f, i) for f, src in PYBULLET.items() for i in range(src.count)]
    return tuple(out)


def all_families() -> list[str]:
    FAMILIES, PYBULLET = _family_tables()
    return list(FAMILIES) + list(PYBULLET)


def list_objects(split: str | None = None, family: str | None = None) -> list[ObjectRecord]:
    """Library objects, optionally only one split and/or family, in a fixed order."""
    if split is not None and split not in SPLITS:
        raise InputError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
    if family is not None and family not in all_families():
        raise InputError(f"unknown object family {family!r}; known: {', '.join(all_families())}")
    return [r for r in _all_records() if (split is None or r.split == split) and (family is None or r.family == family)]


def get_object(object_id: str) -> ObjectRecord:
    """The record for `object_id`. Procedural ids with any seed are valid (beyond the listed
    LIBRARY_SEEDS too); pybullet ids must name a file that exists in the index range. A pose
    suffix (`@p2`) gives the base object's record with that pose."""
    base_id, pose = split_pose(object_id)
    family, index = parse_id(base_id)
    FAMILIES, PYBULLET = _family_tables()
    if family in PYBULLET and index >= PYBULLET[family].count:
        raise InputError(f"{object_id}: {family} has objects 0000..{PYBULLET[family].count - 1:04d}")
    if family not in FAMILIES and family not in PYBULLET:
        raise InputError(f"unknown object family {family!r} in {object_id!r}; known: {', '.join(all_families())}")
    record = _record(family, index)
    if pose is None:
        return record
    return replace(record, id=f"{record.id}{POSE_MARK}{pose}", pose=pose)


def load_mesh(object_id: str):
    """The object's mesh in metres: a procedural object as generated (already a closed
    solid), a pybullet_data one raw at its URDF scale (the cache repairs it); a posed id
    (`@p<K>`) that mesh in its resting pose (`objects.poses.rest_pose`)."""
    record = get_object(object_id)
    if record.source == "procedural":
        from regiongrasp_cli.objects.families import make_object

        mesh = make_object(record.family, record.index)
    else:
        from regiongrasp_cli.objects.bundled import load_pybullet_mesh

        mesh = load_pybullet_mesh(record.family, record.index)
    if record.pose is None:
        return mesh
    from regiongrasp_cli.objects.poses import pose_seed, rest_pose

    return rest_pose(mesh, pose_seed(record.base_id, record.pose))


def manifest() -> dict:
    """Readable description of the library: families, rules, and every object id per split."""
    FAMILIES, PYBULLET = _family_tables()
    families = {}
    for name, fam in FAMILIES.items():
        families[name] = {"source": "procedural", "description": fam.description,
                          "size_range_m": list(fam.size_range), "listed_seeds": LIBRARY_SEEDS,
                          "licence": PROCEDURAL_LICENCE, "ood": name in OOD_FAMILIES}
    for name, src in PYBULLET.items():
        families[name] = {"source": "pybullet_data", "description": src.description, "files": src.urdf,
                          "count": src.count, "origin": src.source, "licence": src.licence, "ood": name in OOD_FAMILIES}
    splits = {s: [r.id for r in _all_records() if r.split == s] for s in SPLITS}
    return {
        "version": MANIFEST_VERSION,
        "rules": {
            "ids": "<family>-<NNNN>; NNNN = seed (procedural) or file index (pybullet_data)",
            "poses": "<id>@p<K>: the object in a stable resting pose chosen by pose seed K; same split as <id>; not listed",
            "ood": f"whole families held out of training: {', '.join(OOD_FAMILIES)}",
            "split": "sha256(id) first 8 bytes big-endian mod 1000: <800 train, <900 val, else test; single pybullet models: test",
        },
        "families": families,
        "counts": {s: len(v) for s, v in splits.items()},
        "splits": splits,
    }


def manifest_json() -> str:
    return json.dumps(manifest(), indent=1) + "\n"
