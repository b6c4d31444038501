"""How the batch kernel cuts a batch into thread tasks (`fixed_step.batch_blocks`,
`kernels.batch.block_start`): every run in exactly one block, every thread as many blocks and,
within 8, as many runs, the large blocks starting on multiples of 8, and a batch split across
every thread it has runs for."""

from __future__ import annotations

from itertools import pairwise

from hypothesis import given, settings
from hypothesis import strategies as st

from edgeagree.kernels.batch import block_start
from edgeagree.simulation.fixed_step import BATCH_BLOCK, batch_blocks


@settings(deadline=None)
@given(st.integers(1, 20_000), st.integers(1, 64))
def test_blocks_partition_the_runs_evenly(n_runs, threads):
    nb = batch_blocks(n_runs, threads)
    assert 1 <= nb <= n_runs
    starts = [block_start.py_func(i, n_runs, nb) for i in range(nb + 1)]
    assert starts[0] == 0 and starts[-1] == n_runs
    sizes = [b - a for a, b in pairwise(starts)]
    assert min(sizes) >= 1
    aligned = 32 * nb <= n_runs
    if aligned:
        assert all(s % 8 == 0 for s in starts[:-1])
    slack = 8 if aligned else 1  # each start moves by at most 4 to its multiple of 8
    assert max(sizes) <= n_runs / nb + slack and max(sizes) <= BATCH_BLOCK + slack
    if threads <= n_runs:  # prange gives each thread nb / threads consecutive blocks
        assert nb % threads == 0
        k = nb // threads
        shares = [starts[(t + 1) * k] - starts[t * k] for t in range(threads)]
        assert max(abs(s - n_runs / threads) for s in shares) <= slack


def test_a_thousand_runs_on_two_threads_and_small_batches():
    # the paper's batch: 16 blocks, 504 and 496 runs per thread (blocks of 64: 512 and 488);
    # 31 runs: 15 and 16 (aligning blocks this small gave 8 and 23)
    for n_runs, nb, half in [(1000, 16, 504), (31, 2, 15)]:
        assert batch_blocks(n_runs, 2) == nb
        assert block_start.py_func(nb // 2, n_runs, nb) == half
