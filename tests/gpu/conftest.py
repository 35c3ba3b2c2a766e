"""GPU-only tests: everything here is skipped cleanly without CUDA."""

import pytest
import torch

if not torch.cuda.is_available():
    collect_ignore_glob = ["test_*.py"]


@pytest.fixture
def cuda_device() -> str:
    if not torch.cuda.is_available():
        pytest.skip("needs CUDA")
    return "cuda"
