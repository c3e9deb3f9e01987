"""The Python API: grasps of the example mug from its file and from arrays, then a run folder.

    python examples/api_example.py [OUT_DIR]        # OUT_DIR default: mug-api-grasps
"""

import sys
from pathlib import Path

import trimesh

import regiongrasp_cli as rg

MUG = Path(__file__).with_name("mug.obj")
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("mug-api-grasps")

model = rg.load_model()  # the bundled weights and open hand, loaded once for every call below
result = model.generate(MUG, center=(0, -0.04, 0.045), n=10, seed=0)
print(f"{len(result)} grasps: hand_pose {result.hand_pose.shape}, hand vertices {result.vertices.shape}")
print(f"thumb on the region: {result.metrics['region_contact'].mean():.0%}, mean CR {result.metrics['cr'].mean():.2f}")

mesh = trimesh.load(MUG, process=False)  # the same mug as arrays; the region around vertex 0
near_rim = model.generate((mesh.vertices, mesh.faces), vertex=0, n=5, metrics="none")
print(f"{len(near_rim)} grasps around vertex 0, region centre {near_rim.region.center.round(3).tolist()}")

result.write(out, overwrite=True)  # the folder `regiongrasp generate` writes; replaces only a run folder
print(f"wrote {out}/ (open {out}/viewer.html in a browser)")
