"""Test-session settings.

Two xdist workers on a 2-core machine, each with OpenBLAS's default of one thread per core,
oversubscribe the cores, and OpenBLAS threads spin while they wait for each other: a
300 x 300 Cholesky of the structured LMI took 0.34 s instead of 2 ms that way. The workers
inherit this process's environment, so one BLAS thread each is set here, before they start
(and before numpy is imported by the tests). An explicit setting in the environment wins.
The same goes for the folder of the logarithmic map's tables on disk (a temporary one).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# The logarithmic map's tables are kept on disk between processes; the tests keep theirs in a
# folder of this session (shared by the workers, which inherit the variable), not the user's.
if "EDGEAGREE_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="edgeagree-test-cache-")
    os.environ["EDGEAGREE_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, True)
