"""User agent models for tutorial 2, referenced from scenarios as ``"my_agents:<function>"``.

A user model is a function ``f(x, v, t, **params)`` that takes ``x`` and ``v`` of shape
``(..., dim)`` and returns an array of the same shape (Eq. (6) of the paper:
``v_i' = f(x_i, v_i, t) + u_i``). The module must be importable: from the current folder,
the folder of the running script, or ``PYTHONPATH``.
"""

from __future__ import annotations

import numpy as np


def pendulum(x, v, t, g=0.02, c=0.01):
    """A damped pendulum per component: ``f = -g sin(x) - c v``.

    Globally Lipschitz with the exact constants ``xi_1 = g`` (``|sin'| <= 1``) and ``xi_2 = c``.
    """
    return -g * np.sin(x) - c * v


def cubic(x, v, t, k=0.05):
    """Cubic damping per component: ``f = -k v^3``.

    Only locally Lipschitz: ``|f(v) - f(w)| / |v - w|`` grows like ``3 k |v|^2``, so no
    global constant ``xi_2`` exists and Assumption 1 fails.
    """
    return -k * v**3
