"""One torch thread: on this shared 2-core machine two threads run the small batched
optimisations of these tests several times slower (measured), not faster."""

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
