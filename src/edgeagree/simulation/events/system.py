"""The closed loop, Eq. (dyn1), as a piecewise-affine system in one stacked state.

State ``z = [vec x; vec v]`` of length ``n = 2 N dim`` (agent-major: entry ``i dim + c`` of
each half is component ``c`` of agent ``i``). Channels (the measured scalars) are the
``2 L dim`` entries of ``y = C z = [x_e; v_e]``, ``x_e = (E^T \\otimes I) x``: channel
``k dim + c`` is component ``c`` of ``x_tail - x_head`` of edge ``k``, channel
``L dim + k dim + c`` the same for ``v``. With the quantized channels ``q`` the loop is

$$
\\dot x = v, \\qquad \\dot v = F(x, v) - \\alpha (E_\\odot^w \\otimes I) Q(x_e)
- \\beta (E_\\odot^w \\otimes I) Q(v_e),
$$

i.e. ``z' = A_f z + c_f + B q`` with ``B`` the input matrix of this module (head ``i`` of edge
``k`` gets ``+alpha w_k`` resp. ``+beta w_k``), and ``F`` affine on each region of the model:
``f = 0`` (double integrator), ``f = A_x x + A_v v`` (linear) or, for Chua's circuit, the
Jacobian of the piece of ``v_1`` (``< -1``, ``[-1, 1]``, ``> 1``) plus a constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...graph import Digraph
from ...models import AgentModel

__all__ = ["LoopSystem", "build_system"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LoopSystem:
    """Matrices of the closed loop shared by every mode.

    Attributes
    ----------
    N, L, dim, n : int
        Agents, edges, components, state length ``2 N dim``.
    C : (2 L dim, n) ndarray
        Channel map ``y = C z``.
    B : (n, 2 L dim) ndarray
        Input map of the quantized channels.
    Ax : (dim, dim) ndarray
        ``df/dx`` (zero except for the linear model).
    Av : (3, dim, dim) ndarray
        ``df/dv`` on the model's regions (Chua: ``v_1 < -1``, ``|v_1| <= 1``, ``v_1 > 1``;
        one region otherwise, repeated).
    cv : (3, dim) ndarray
        Constant part of ``f`` on each region.
    kinks : bool
        True when the model has region boundaries (Chua: ``v_1 = -1`` and ``v_1 = 1``).
    """

    N: int
    L: int
    dim: int
    n: int
    C: Array
    B: Array
    Ax: Array
    Av: Array
    cv: Array
    kinks: bool

    def field(self, regions: NDArray[np.int64]) -> tuple[Array, Array]:
        """``(A_f, c_f)``, the model part of ``z' = A_f z + c_f + B q`` for agent regions."""
        N, d, n = self.N, self.dim, self.n
        A = np.zeros((n, n))
        c = np.zeros(n)
        A[: N * d, N * d :] = np.eye(N * d)
        for i in range(N):
            r0 = N * d + i * d
            A[r0 : r0 + d, i * d : (i + 1) * d] = self.Ax
            A[r0 : r0 + d, r0 : r0 + d] = self.Av[regions[i]]
            c[r0 : r0 + d] = self.cv[regions[i]]
        return A, c

    def region_of(self, v1: float) -> int:
        """The model region of an agent with first velocity component ``v1``."""
        if not self.kinks:
            return 1
        return 0 if v1 < -1.0 else (2 if v1 > 1.0 else 1)


def _chua_pieces(p: Array) -> tuple[Array, Array]:
    zeta, tau, chi, a, b = (float(t) for t in p)
    Av = np.zeros((3, 3, 3))
    cv = np.zeros((3, 3))
    for r, (s, l0) in enumerate(((b, -(a - b)), (a, 0.0), (b, a - b))):
        Av[r] = [[-zeta * (1.0 + s), zeta, 0.0], [tau, -tau, tau], [0.0, -chi, 0.0]]
        cv[r, 0] = -zeta * l0
    return Av, cv


def build_system(graph: Digraph, model: AgentModel, alpha: float, beta: float) -> LoopSystem:
    """Assemble [LoopSystem][edgeagree.simulation.events.system.LoopSystem] for a built-in model.

    Parameters
    ----------
    graph : Digraph
    model : AgentModel
        Code 0 (double integrator), 1 (Chua) or 2 (linear); user models (code -1) get a zero
        model part here and their ``f`` is added by the integrator.
    alpha, beta : float
        Gains of Eq. (quantizedpro).
    """
    N, L, d = graph.num_nodes, graph.num_edges, model.dim
    n, m = 2 * N * d, 2 * L * d
    C = np.zeros((m, n))
    B = np.zeros((n, m))
    for k in range(L):
        j, i, w = int(graph.tails[k]), int(graph.heads[k]), float(graph.weights[k])
        for c in range(d):
            for half, gain in ((0, alpha), (1, beta)):
                ch = half * L * d + k * d + c
                off = half * N * d
                C[ch, off + j * d + c] = 1.0
                C[ch, off + i * d + c] = -1.0
                B[N * d + i * d + c, ch] = gain * w
    Ax = np.zeros((d, d))
    Av = np.zeros((3, d, d))
    cv = np.zeros((3, d))
    kinks = model.code == 1
    if model.code == 1:
        Av, cv = _chua_pieces(model.param_vector)
    elif model.code == 2:
        Ax = model.param_vector[: d * d].reshape(d, d).copy()
        Av[:] = model.param_vector[d * d :].reshape(d, d)
    return LoopSystem(N, L, d, n, C, B, Ax, Av, cv, kinks)
