"""Shared by the agent tests."""

import pytest
import torch


@pytest.fixture
def one_thread():
    """Small models run faster on one thread, the more so on a shared CPU."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
