"""Object library: procedural families, pybullet_data meshes, splits and a per-object geometry cache."""
