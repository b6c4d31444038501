"""The numbers printed in the paper, in one place, each with where it is printed.

These are the published values the tests, the audit and the reproduction compare against.
They are data, not truths: several are wrong (see the errata page of the documentation), and
nothing in the package computes with them unless a caller asks for the published variant.
"""

from __future__ import annotations

__all__ = [
    "PAPER_DELTA_L",
    "PAPER_DELTA_L_MAX",
    "PAPER_EDGES",
    "PAPER_L_HAT_E",
    "PAPER_L_HAT_O",
    "PAPER_PI",
    "PAPER_SIGMA",
    "PAPER_TABLE1",
    "PAPER_WEIGHTS",
    "PAPER_XI",
]

#: Sec. 4: the graph of Fig. 1 as (tail, head) pairs, 1-based; e1..e4 the tree, e5 the co-tree.
PAPER_EDGES = ((1, 2), (2, 3), (3, 4), (3, 5), (5, 1))
#: Sec. 4: ``W = diag{0.12, 0.24, 0.44, 0.43, 0.09}``.
PAPER_WEIGHTS = (0.12, 0.24, 0.44, 0.43, 0.09)
#: Sec. 4: ``sigma = 1.64``.
PAPER_SIGMA = 1.64
#: Sec. 4: the essential edge Laplacian ``L_hat_e``, printed to two decimals.
PAPER_L_HAT_E = (
    (0.21, 0.09, 0.00, 0.09),
    (-0.12, 0.24, 0.00, 0.00),
    (0.00, -0.24, 0.44, 0.00),
    (0.00, -0.24, 0.00, 0.43),
)
#: Sec. 4: ``L_hat_O = E_T^T E_odot^w``, printed to two decimals.
PAPER_L_HAT_O = (
    (0.12, 0.00, 0.00, 0.00, -0.09),
    (-0.12, 0.24, 0.00, 0.00, 0.00),
    (0.00, -0.24, 0.44, 0.00, -0.00),
    (0.00, -0.24, 0.00, 0.43, 0.00),
)
#: Sec. 4: the Lipschitz constants ``(xi_1, xi_2)`` of Chua's circuit (4.7 times too small).
PAPER_XI = (0.0, 4.3871e-3)
#: Table 1: ``delta_u`` -> agreement error.
PAPER_TABLE1 = {0.01: 0.005, 0.1: 0.05, 1.0: 0.62, 2.0: 1.98, 3.0: 4.45}
#: Sec. 4.2: the admissible bound ``delta_l < 0.0301`` of Eq. (lccond).
PAPER_DELTA_L_MAX = 0.0301
#: Sec. 4.2: ``pi = 0.5387`` at ``delta_l = 0.01``.
PAPER_PI = 0.5387
#: Sec. 4.2: the ``delta_l`` of Figs. 3-4.
PAPER_DELTA_L = 0.01
