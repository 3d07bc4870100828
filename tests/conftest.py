"""Test-session settings shared by every test file."""

import pytest
import torch as th

# One torch thread per test process: pytest-xdist runs one process per core, and the networks under test are small,
# so more threads per process only compete for the same cores
th.set_num_threads(1)


@pytest.fixture
def one_torch_thread():
    """One torch thread during the test (as the experiment runner trains: on 2 busy cores, a second thread makes small
    fits many times slower), and the count before it back after it."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)
