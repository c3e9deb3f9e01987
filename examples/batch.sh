#!/usr/bin/env bash
# Select regions on several meshes and centres from a shell loop; one JSON summary per run.
# Usage: examples/batch.sh [OUTDIR]   (from any folder)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-batch-out}
mkdir -p "$out"
while read -r mesh centre; do
  name=$(basename "$mesh" .obj)_$(echo "$centre" | tr ',.-' '_pm')
  if regiongrasp region "$here/$mesh" --center "$centre" --out "$out/$name.ply" --overwrite --json > "$out/$name.json"; then
    echo "ok   $mesh $centre" >&2
  else
    echo "FAIL $mesh $centre (exit $?)" >&2
  fi
done <<'LIST'
mug.obj 0,-0.04,0.045
mug.obj 0.0,0.0,0.0
bottle.obj 0.034,0,0.08
box.obj 0.0175,0,0.06
LIST
