"""Test-wide settings."""

import torch

# One thread per process, as training uses: on a loaded 2-core machine torch's default of one
# thread per core makes the tiny test runs many times slower.
torch.set_num_threads(1)
