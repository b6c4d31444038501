"""Test-session settings.

Two xdist workers on a 2-core machine, each with OpenBLAS's default of one thread per core,
oversubscribe the cores, and OpenBLAS threads spin while they wait for each other: a
300 x 300 Cholesky of the structured LMI took 0.34 s instead of 2 ms that way. The workers
inherit this process's environment, so one BLAS thread each is set here, before they start
(and before numpy is imported by the tests). An explicit setting in the environment wins.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
