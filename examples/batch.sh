#!/usr/bin/env bash
# Regions and grasps for several meshes and centres from a shell loop: for each line, the
# region alone (a coloured PLY) and 10 grasps (a run folder); one JSON summary per step.
# Usage: examples/batch.sh [OUTDIR]   (from any folder)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-batch-out}
mkdir -p "$out"
while read -r mesh centre; do
  name=$(basename "$mesh" .obj)_$(echo "$centre" | tr ',.-' '_pm')
  if regiongrasp region "$here/$mesh" --center "$centre" --out "$out/$name.ply" --overwrite --json > "$out/$name.json" &&
     regiongrasp generate "$here/$mesh" --center "$centre" -n 10 --out "$out/$name" --overwrite --json > "$out/$name.grasps.json"; then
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
