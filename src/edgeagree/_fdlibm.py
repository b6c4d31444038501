"""The constants of fdlibm's ``ln`` and ``exp`` (``e_log.c``, ``e_exp.c``), shared by the
logarithmic quantizer of [edgeagree.quantizers][] and the compiled kernels.

Both evaluate the same fixed sequence of IEEE operations with these constants, so that they
agree bit for bit, at cell boundaries too (no libm whose last bit may differ between numpy's
SIMD loops and the C library), and the kernels' loops over runs vectorise.
"""

from __future__ import annotations

__all__ = [
    "INV_LN2",
    "LG1",
    "LG2",
    "LG3",
    "LG4",
    "LG5",
    "LG6",
    "LG7",
    "LN2_HI",
    "LN2_LO",
    "LOG_CLIP",
    "MANT",
    "ONE_BITS",
    "P1",
    "P2",
    "P3",
    "P4",
    "P5",
    "SQRT2",
    "TINY",
]

#: The smallest positive normal double.
TINY = 2.2250738585072014e-308

# ln and exp of the logarithmic map as fixed sequences of IEEE operations (fdlibm's e_log.c and
# e_exp.c: reduction to [sqrt(2)/2, sqrt(2)) resp. [-ln2/2, ln2/2] and the same polynomials, both
# below 1 ulp), written out here and in edgeagree.kernels in the same order, so that this map and
# the compiled kernel agree bit for bit, at cell boundaries too (no libm whose last bit may differ
# between numpy's SIMD loops and the C library), and the kernel's loop over runs vectorises.
LN2_HI, LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e00
LG1, LG2, LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
LG4, LG5, LG6 = 2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01
LG7 = 1.479819860511658591e-01
P1, P2, P3 = 1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05
P4, P5 = -1.65339022054652515390e-06, 4.13813679705723846039e-08
SQRT2 = 1.4142135623730951
MANT = (1 << 52) - 1
ONE_BITS = 1023 << 52
# The log-domain cell centre is clipped to ``[-LOG_CLIP, LOG_CLIP]`` before ``exp``: beyond
# ``ln(float max) ~ 709.8`` and ``ln(2**-1075) ~ -745.1`` the result saturates anyway.
LOG_CLIP = 800.0
