"""Export a family-stratified subset of the object library's train split as meshes, the
input of `regiongrasp pretrain --objects DIR` (how the bundled O-Enc was pretrained).

    python examples/export_pretrain_objects.py OUT_DIR [PER_FAMILY=30]
"""

import sys
from pathlib import Path

from regiongrasp_cli.objects.io import export_mesh
from regiongrasp_cli.objects.library import list_objects, load_mesh


def main() -> None:
    out = Path(sys.argv[1])
    per_family = int(sys.argv[2]) if len(sys.argv) > 2 else 30
    out.mkdir(parents=True, exist_ok=True)
    by_family: dict[str, list] = {}
    for record in list_objects("train"):
        by_family.setdefault(record.family, []).append(record)
    written = 0
    for family, records in sorted(by_family.items()):
        for record in records[:per_family]:
            path = out / f"{record.id}.obj"
            if not path.exists():
                export_mesh(load_mesh(record.id), path)
                written += 1
    print(f"{written} meshes written to {out}")


if __name__ == "__main__":
    main()
