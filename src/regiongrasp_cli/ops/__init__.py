"""Pure tensor operations shared by every stage: rotations, farthest point sampling, kNN."""
