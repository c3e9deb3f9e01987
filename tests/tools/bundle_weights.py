"""Write a training run's weights as the bundled file: floats stored as float16, metadata kept.

    python tests/tools/bundle_weights.py runs/v13/model.safetensors \
        src/regiongrasp_cli/weights/regiongrasp-open-cpu.safetensors

The loader casts float16 back up to float32 (`model.weights`); integer tensors are kept as
they are. The metadata of the training run (config, step, dataset hash, ...) is copied and
`stored_dtype` added. Prints the sha256 for the model card.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

from safetensors import safe_open
from safetensors.torch import save_file


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src", type=Path, help="model.safetensors of a training run")
    parser.add_argument("dst", type=Path, help="the bundled file to write")
    args = parser.parse_args()
    with safe_open(str(args.src), "pt") as f:
        meta = dict(f.metadata() or {})
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    tensors = {k: v.half().contiguous() if v.is_floating_point() else v.contiguous() for k, v in tensors.items()}
    meta["stored_dtype"] = "float16 (loaded into float32 parameters)"
    save_file(tensors, str(args.dst), metadata=meta)
    print(f"{args.dst}: {args.dst.stat().st_size} bytes, sha256 {hashlib.sha256(args.dst.read_bytes()).hexdigest()}")


if __name__ == "__main__":
    main()
