"""Compiled (numba) kernels for the quantized closed loop of Eq. (dyn1).

The right-hand side of agent ``i`` (the head of its in-edges ``e_k = (j, i)``) is

$$
\\dot x_i = v_i, \\qquad
\\dot v_i = f(x_i, v_i, t) + \\sum_{k:\\, \\mathrm{head}(k) = i} w_k
    \\big(\\alpha\\, Q(x_j - x_i) + \\beta\\, Q(v_j - v_i)\\big),
$$

Eq. (quantizedpro). Since ``x_e = E^T x`` has entries ``x_tail - x_head = x_j - x_i``, this is
also Eq. (dyn1), ``-sigma^2 (E_odot^w (x) I_n) Q(x_e) - ...``, term by term.

The package's modules: `scalar` (the quantizer maps and stop codes every kernel shares),
`llvm` (hand-written LLVM IR: bitcasts, prefetch, non-temporal row stores), `batch` (the
batch layout) and `csr` (one run, in-edges sorted by head). Two layouts, chosen by the
fixed-step engine of [edgeagree.simulation][]:

* [integrate_batch][edgeagree.kernels.integrate_batch] - state ``(N, dim, B)``, the batch
  innermost and contiguous so that the edge loop vectorises across runs (the quantizers are
  branch-free for that). ``prange`` runs over blocks of runs; each block is integrated over
  the whole horizon by one thread with its own scratch arrays (no synchronisation per step).
* [integrate_csr][edgeagree.kernels.integrate_csr] - one run, state interleaved per node
  ``Y = [x_i, v_i]`` of shape ``(N, 2 dp)`` (padded so that a row of a 3-D agent is one cache
  line, and one gather brings both of a tail's states), in-edges sorted by head (CSR);
  ``dim`` is fixed at compile time ([dim_tag][edgeagree.kernels.dim_tag]), so the component
  loops unroll. Tableaux whose ``a`` has only a sub-diagonal, every entry of it nonzero
  ([chain_tableau][edgeagree.kernels.chain_tableau]: Euler, Heun, RK4). Small graphs
  run the whole horizon in one compiled serial loop; large ones (``parallel=True``) split
  every stage over the threads by node ranges (chunks of about 8192 in-edges, no atomics: each
  chunk owns its nodes' sums), and a stage of a chunk is a few passes that stay in cache:
  gather the differences (for rows of one line, ``dim`` 3 or 4, each edge's row difference
  as vectors), quantize them in one vectorised loop (the uniform map by multiplication, the
  logarithmic one through its tables), add the weighted terms onto the heads, and update the
  rows with whole-line non-temporal stores (`csr._csr_chunk`).

The quantizers evaluate exactly the operations of [edgeagree.quantizers][] (the
logarithmic one through fdlibm's ``ln``/``exp`` written out there, not libm), so they agree
with it bit for bit. Both layouts evaluate the same floating-point expressions in the same
order (the sum over a head's in-edges in increasing edge index, the stage sums
``b_1 k_1 + b_2 k_2 + ...`` left to right), so a CSR run equals a batch run bit for bit,
whatever the number of threads. ``fastmath`` is off (floor must be exact, results
deterministic); ``error_model="numpy"`` (a division by zero gives inf instead of a Python
exception: the check that raises it kept every loop with a division from vectorising).
Compilation is cached on disk (``cache=True``).

Divergence: after every step each run is checked (fused with the final stage update); a run
with a state entry that is not finite or exceeds ``thr`` in magnitude is stopped
(``status`` 1, 2 or 3: see ``STOP_REASONS``), its stopping step and lowest offending agent
are recorded, nothing is saved
for it afterwards and (in a batch) its state is zeroed so that it costs no further NaN
arithmetic.
"""

from __future__ import annotations

from .batch import chain_tableau, couple_block, couple_hysteretic, integrate_batch
from .csr import (
    aligned_zeros,
    csr_by_head,
    csr_chunks,
    csr_step,
    dim_tag,
    integrate_csr,
    pack_state,
    padded_dim,
    single_cells,
)
from .scalar import STOP_REASONS, agent_stop_code, quantize

__all__ = [
    "STOP_REASONS",
    "agent_stop_code",
    "aligned_zeros",
    "chain_tableau",
    "couple_block",
    "couple_hysteretic",
    "csr_by_head",
    "csr_chunks",
    "csr_step",
    "dim_tag",
    "integrate_batch",
    "integrate_csr",
    "pack_state",
    "padded_dim",
    "quantize",
    "single_cells",
]
