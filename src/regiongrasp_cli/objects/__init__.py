"""Object library: procedural families, pybullet_data meshes, splits and a per-object geometry cache.

Modules (import the one you need; nothing heavy is loaded here):

- `families`: `FAMILIES[name].make(seed)` / `make_object(name, seed)`: a closed solid in
  metres, z up, resting on z = 0, centred in x/y, deterministic from (family, seed);
- `bundled`: meshes read in place from the installed `pybullet_data` (URDF scale applied,
  kept in their own URDF frame), with each family's source and licence;
- `library`: stable ids (`mug-0042`, `pb-random-0123`, posed `hammer-0003@p2`), splits
  (train / val / test / ood), `list_objects`, `get_object`, `load_mesh`, `manifest`
  (committed as `manifest.json`);
- `poses`: `rest_pose(mesh, seed)`: the object lying in one of its stable poses on a plane;
- `repair`: `make_solid(mesh)`: watertight or refused with a reason;
- `sdf`: `SDFGrid`, `build_sdf_grid(mesh)`, `query_sdf(grid, points)` (negative inside,
  metres, differentiable in torch);
- `convex`: `convex_parts(mesh, max_hull_vertices=64)` for pybullet;
- `cache`: `object_geometry(id)` / `geometry(mesh)`: all of the above, built once under
  `resources.cache_dir()/objects/<sha256>/`;
- `io`: `export_mesh(mesh, path)`.
"""
