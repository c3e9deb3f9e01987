import torch

# Tiny models: one thread avoids OpenMP contention on the shared 2-core machine.
torch.set_num_threads(1)
