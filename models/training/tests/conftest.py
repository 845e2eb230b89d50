import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, HERE)

try:  # CPU is shared in CI: one thread keeps tests predictable.
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover - the dataset tests run without torch
    pass
