"""Test-session settings shared by every test file."""

import torch as th

# One torch thread per test process: pytest-xdist runs one process per core, and the networks under test are small,
# so more threads per process only compete for the same cores
th.set_num_threads(1)
