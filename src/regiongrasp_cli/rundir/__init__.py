"""The generate run folder: what `regiongrasp generate` writes and `metrics`, `view` and
`render` read (grasps.json, grasps.npz, hands/, object.obj, region.ply, scene.glb, then
viewer.html and report.* beside them). This package owns its format id and file names (`format`), what
goes in it (`content.RunContent`), its writer (`write`), its readers (`read`) and the checks
a read folder passes (`check`). It sits below the packages that make or use a run folder."""
