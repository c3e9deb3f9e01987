"""Hand fitting: the differentiable hand, the object it is fitted to and the optimiser that
fits it, shared by the synthesiser (`synth`) and `generate --refine` (`grasps.refine`).

`hand` (`FitHand`: hand model, vertex sets, joint limits, grasp pre-shapes) and `scene`
(`Scene`: mesh, SDF grid, surface sample, targets) are what `energies` (batched torch terms:
penetration both ways, pad contact, thumb target, force closure, limits, prior, segments)
scores and `optimise` (Adam over rotation, translation and joint angles, best kept)
minimises. `retarget` fits one hand model to another's posed hands (joints and surface):
MANO onto open-hand grasps for `generate --hand mano`. Default weights and optimiser
settings: configs/fitting.toml.
"""
