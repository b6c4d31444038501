"""edgeagree: edge agreement of multi-agent systems with quantized measurements.

The package implements Zeng, Wang and Zheng, "Edge Agreement of Multi-agent System with
Quantized Measurements via the Directed Edge Laplacian". Its modules, in the one direction in
which they depend on each other:

1. ``errors`` - the exception hierarchy rooted at :class:`EdgeAgreeError`.
2. ``graph`` - :class:`Digraph` and its matrices ``E``, ``E_odot``, ``W``, ``L_G``, ``L_e``;
   quasi-strong connectivity (Sec. 2).
3. ``edgespace`` - the spanning-tree decomposition ``T``, ``R``, ``S_e``, ``L_hat_e``,
   ``L_hat_O`` and the checks of Lemmas 1-3 (Sec. 2, Sec. 3.2).
"""

from __future__ import annotations

from .edgespace import EdgeSpace, LemmaCheck, check_lemmas, decompose
from .errors import (
    ConfigError,
    EdgeAgreeError,
    GraphError,
    NotQuasiStronglyConnectedError,
    SimulationError,
    TooLargeError,
    UnknownChoiceError,
)
from .graph import (
    Digraph,
    adjacency,
    edge_laplacian,
    in_incidence,
    incidence,
    is_quasi_strongly_connected,
    laplacian,
    roots,
    weight_matrix,
    weighted_in_incidence,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "Digraph",
    "EdgeAgreeError",
    "EdgeSpace",
    "GraphError",
    "LemmaCheck",
    "NotQuasiStronglyConnectedError",
    "SimulationError",
    "TooLargeError",
    "UnknownChoiceError",
    "__version__",
    "adjacency",
    "check_lemmas",
    "decompose",
    "edge_laplacian",
    "in_incidence",
    "incidence",
    "is_quasi_strongly_connected",
    "laplacian",
    "roots",
    "weight_matrix",
    "weighted_in_incidence",
]
