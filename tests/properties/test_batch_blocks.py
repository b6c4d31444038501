"""How the batch kernel cuts a batch into thread tasks (`fixed_step.batch_blocks`,
`kernels.batch.block_start`): every run in exactly one block, every thread as many blocks,
the blocks as even as alignment allows and starting on a multiple of 8 where they are large
enough, and a batch split across every thread it has runs for."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from edgeagree.kernels.batch import block_start
from edgeagree.simulation.fixed_step import BATCH_BLOCK, batch_blocks


@settings(deadline=None)  # the first example loads the compiled block_start
@given(st.integers(1, 20_000), st.integers(1, 64))
def test_blocks_partition_the_runs_evenly(B, threads):
    nb = batch_blocks(B, threads)
    assert 1 <= nb <= B
    if threads <= B:  # every thread gets a block, and as many as the others
        assert nb % threads == 0
    starts = [block_start.py_func(i, B, nb) for i in range(nb + 1)]
    assert starts[0] == 0 and starts[-1] == B
    sizes = [b - a for a, b in itertools.pairwise(starts)]
    assert min(sizes) >= 1
    aligned = 8 * nb <= B
    if aligned:
        assert all(s % 8 == 0 for s in starts[:-1])
    even = -(-B // nb)  # the size of an even split, rounded up
    assert max(sizes) <= even + (7 if aligned else 0)
    assert max(sizes) <= BATCH_BLOCK + 7


def test_a_thousand_runs_on_two_threads():
    # the paper's batch: 16 blocks, 504 and 496 runs per thread (blocks of 64: 512 and 488)
    nb = batch_blocks(1000, 2)
    starts = [block_start.py_func(i, 1000, nb) for i in range(nb + 1)]
    assert nb == 16 and starts[8] == 496
